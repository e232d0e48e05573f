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
// The same from toe trajectories (left, right) already scaled to the reference leg length: the
// measure for any rig's toes.
FootSkating MeasureToeSkating(const std::array<std::vector<Eigen::Vector3d>, 2>& toes, double fs);

// Names of the ranges of motion measured (left and right averaged).
inline constexpr std::array<const char*, 5> kRangeNames = {
    "hip_flexion", "knee_flexion", "ankle_flexion", "shoulder_swing", "elbow_flexion"};

// Which feet support (DESIGN.md section 4): a foot supports while its toe or its ankle is within
// kSupportHeight of that joint's lowest height within +-kSupportWindow s and moves slower than
// kSupportSpeed horizontally (legs scaled to kReferenceLegLength). Fractions of the frames.
inline constexpr double kSupportHeight = 0.03, kSupportWindow = 0.4, kSupportSpeed = 0.5;
struct SupportMeasures {
  double stance_left = 0.0, stance_right = 0.0;              // each foot supporting
  double flight = 0.0;                                       // neither foot supporting
  double double_support = 0.0;                               // both
  double heel_peak_left_cm = 0.0, heel_peak_right_cm = 0.0;  // mean per-stride peak ankle height
                                                             // above its lowest, scaled legs
  double step_width_cm = 0.0;  // mean lateral distance of the supporting ankles, scaled legs
};
SupportMeasures MeasureSupport(const Skeleton& skeleton, const std::vector<Pose>& frames,
                               double fs);

// Foot skating as published by Ling et al. 2020 (Motion VAEs, Table 1), cm per frame: per foot
// joint (toes and ankles) and frame resampled to 30 Hz, the horizontal displacement d weighted by
// (2 - 2^(h/H)) when the joint's height h above the floor (y = 0) is below H = 3.3 cm, else 0;
// mean over frames and joints. Legs scaled to kReferenceLegLength.
double PublishedFootSkating(const Skeleton& skeleton, const std::vector<Pose>& frames, double fs);

struct GaitMeasures {
  double stride_hz = 0.0;             // from the hip flexion signals (autocorrelation), Hz
  std::array<double, 5> range_deg{};  // 5th-to-95th percentile range of each angle, degrees
  double left_right_phase = 0.0;      // right leg's lag behind the left, in cycles (0.5 ideal)
  FootSkating skating;
  double penetration_cm = 0.0;  // deepest toe below `toe_floor`, cm (0 if never below)
  double speed = 0.0;           // mean horizontal pelvis speed, m/s
  SupportMeasures support;
  double published_skating = 0.0;  // PublishedFootSkating, cm per frame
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
