// Placeholder for the OpenGL viewer (issue 4): it reports that the viewer is not built yet.
#include <cstdio>

int main() {
  std::fprintf(stderr,
               "stride-viewer: the interactive viewer is not implemented yet (issue 4).\n"
               "Use `stride fit` and `stride eval` (see README).\n");
  return 1;
}
