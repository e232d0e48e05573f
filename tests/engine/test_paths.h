// Paths the engine tests share.
#ifndef STRIDE_TESTS_ENGINE_TEST_PATHS_H_
#define STRIDE_TESTS_ENGINE_TEST_PATHS_H_

#include "stride/engine/bezier_path.h"

namespace stride::testing {

// 6 m north, a drawn 90 degree corner (broken handles), 6 m east.
inline BezierPath CornerPath() {
  BezierPath p;
  PathPoint a, b, c;
  a.anchor = {0, 0};
  a.handle_in = {0, -1};
  a.handle_out = {0, 1};
  b.anchor = {0, 6};
  b.handle_in = {0, 5};
  b.handle_out = {1, 6};
  b.corner = true;
  c.anchor = {6, 6};
  c.handle_in = {5, 6};
  c.handle_out = {7, 6};
  p.points = {a, b, c};
  return p;
}

}  // namespace stride::testing

#endif  // STRIDE_TESTS_ENGINE_TEST_PATHS_H_
