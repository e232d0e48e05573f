# The viewer (issue 4). Until it exists, a placeholder that links engine and ident.
add_executable(stride-viewer src/main.cc)
target_link_libraries(stride-viewer PRIVATE ident)
target_compile_options(stride-viewer PRIVATE ${STRIDE_WARNINGS})
