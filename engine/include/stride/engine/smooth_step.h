// The smooth step 3x^2 - 2x^3 of x clamped to [0, 1]: every ease in the engine (ramps into and out
// of walking, a swing foot steered onto its plant, speeds eased along a path, the mannequin's
// blend of joint influences).
#ifndef STRIDE_ENGINE_SMOOTH_STEP_H_
#define STRIDE_ENGINE_SMOOTH_STEP_H_

#include <algorithm>

namespace stride {

inline double SmoothStep(double x) {
  x = std::clamp(x, 0.0, 1.0);
  return x * x * (3.0 - 2.0 * x);
}

}  // namespace stride

#endif  // STRIDE_ENGINE_SMOOTH_STEP_H_
