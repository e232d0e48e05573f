// Measures of gait realism (DESIGN.md section 4), computed the same way for mocap clips and for
// synthesized walks: foot skating with fixed thresholds, cadence, ranges of motion, left/right
// phase, ground penetration, and the drift of joint amplitudes over a long walk.
#ifndef STRIDE_ENGINE_GAIT_METRICS_H_
#define STRIDE_ENGINE_GAIT_METRICS_H_

#include <array>
#include <string>
#include <vector>

#include "stride/engine/skeleton.h"

namespace stride {

// Leg length (hip to toe along the bones) that skating figures are scaled to, metres.
inline constexpr double kReferenceLegLength = 0.92;
// A toe is in contact within this height of its own 5th-percentile height, metres.
inline constexpr double kContactHeight = 0.025;

// The q-quantile (0..1) of v, by selection (nearest rank); 0 for an empty v.
double Percentile(std::vector<double> v, double q);

// Mean horizontal toe speed during contact, cm/s, per foot and their mean. Contact: the toe joint
// within kContactHeight of its 5th-percentile height over the frames (fixed thresholds, not the
// foot locking's own detector); the skeleton is scaled so that its leg is kReferenceLegLength.
struct FootSkating {
  double left = 0.0, right = 0.0, mean = 0.0;
};
FootSkating MeasureFootSkating(const Skeleton& skeleton, const std::vector<Pose>& frames,
                               double fs);

// Names of the ranges of motion measured (left and right averaged).
inline constexpr std::array<const char*, 5> kRangeNames = {
    "hip_flexion", "knee_flexion", "ankle_flexion", "shoulder_swing", "elbow_flexion"};

struct GaitMeasures {
  double stride_hz = 0.0;             // from the hip flexion signals (autocorrelation), Hz
  std::array<double, 5> range_deg{};  // 5th-to-95th percentile range of each angle, degrees
  double left_right_phase = 0.0;      // right leg's lag behind the left, in cycles (0.5 ideal)
  FootSkating skating;
  double penetration_cm = 0.0;  // deepest toe below `toe_floor`, cm (0 if never below)
  double speed = 0.0;           // mean horizontal pelvis speed, m/s
};

// Gait measures of frames sampled at fs Hz. `toe_floor` is the toe joint's height when planted
// (the ground is at y = 0).
GaitMeasures MeasureGait(const Skeleton& skeleton, const std::vector<Pose>& frames, double fs,
                         double toe_floor);

// Amplitude drift over a long walk: per joint angle (exp map component) that moves (std >= 0.5
// deg in the first window), the standard deviation in each window of `window_s` seconds against
// the first window's. Returns the largest relative change (0.1 = 10 %); `worst` names the joint.
double AmplitudeDrift(const std::vector<Pose>& frames, double fs, double window_s,
                      std::string* worst);

}  // namespace stride

#endif  // STRIDE_ENGINE_GAIT_METRICS_H_
