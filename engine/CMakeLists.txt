# engine: the runtime. No GL, no GLFW, no ImGui, no ident.
add_library(engine STATIC
  src/exp_map.cc
  src/skeleton.cc
  src/state_space_model.cc
  src/walk_model.cc
  src/model_file.cc
  src/atomic_file.cc
  src/message_text.cc
  src/joint_map.cc
  src/foot_plant.cc
  src/character.cc
  src/gait_inputs.cc
  src/bezier_path.cc
  src/speed_profile.cc
  src/synthesizer.cc
  src/gait_metrics.cc
  src/mannequin.cc
  src/walk_export.cc
  src/batch_synthesizer.cc
  src/locomotion.cc
  src/wander.cc
)
add_library(stride::engine ALIAS engine)
set_target_properties(engine PROPERTIES OUTPUT_NAME stride_engine POSITION_INDEPENDENT_CODE ON)
target_include_directories(engine PUBLIC
  $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include>
  $<INSTALL_INTERFACE:${CMAKE_INSTALL_INCLUDEDIR}>)
target_link_libraries(engine PUBLIC Eigen3::Eigen PRIVATE nlohmann_json::nlohmann_json TinyGLTF::TinyGLTF)
target_compile_definitions(engine PRIVATE STRIDE_VERSION="${PROJECT_VERSION}")
target_compile_options(engine PRIVATE ${STRIDE_WARNINGS})
install(TARGETS engine EXPORT StrideTargets ARCHIVE DESTINATION ${CMAKE_INSTALL_LIBDIR})
install(DIRECTORY include/stride DESTINATION ${CMAKE_INSTALL_INCLUDEDIR})
