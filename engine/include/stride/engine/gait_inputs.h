// The input vectors of each subsystem, built the same way at identification and at run time.
#ifndef STRIDE_ENGINE_GAIT_INPUTS_H_
#define STRIDE_ENGINE_GAIT_INPUTS_H_

#include <Eigen/Core>
#include <string>
#include <vector>

#include "stride/engine/walk_model.h"

namespace stride {

// What the pelvis says at one sample, in the heading frame (x lateral-left, y up, z forward).
struct PelvisFeatures {
  Eigen::Vector3d rotation = Eigen::Vector3d::Zero();  // pelvis rotation, exp map, radians
  Eigen::Vector3d velocity = Eigen::Vector3d::Zero();  // pelvis velocity, m/s
  double height = 0.0;                                 // pelvis height above ground, m
  double phase = 0.0;                                  // gait phase, radians (2*pi per stride)
  double speed = 0.0;                                  // walking speed along the main path, m/s
  double turn_rate = 0.0;  // yaw rate of the main path's heading, rad/s (left turns positive)
};

// Number of inputs of a subsystem of `kind` under `options`.
int InputCount(const ModelOptions& options, SubsystemKind kind);

// Names of those inputs (for tables and plots).
std::vector<std::string> InputNames(const ModelOptions& options, SubsystemKind kind);

// The turn rate a synthesized walker's SP reads: itself up to half the model's turn_rate_limit,
// then easing (C1, tanh) towards the limit, which it never passes. The models were identified on
// turn rates up to about the limit (the rate a typical training walker reaches); a corner turned
// at 1.3 m/s asks 2.3 rad/s, and SP's direct gain (-0.6 rad of pelvis yaw per rad/s) swung the
// pelvis 28 degrees and the feet lost the floor for two steps. A limit of 0: unchanged.
double LimitedTurnRate(const ModelOptions& options, double turn_rate);

// Writes the input of a subsystem of `kind`: `neck` is the Neck joint's exp map (arms only).
// Returns false if u has the wrong size.
bool SubsystemInput(const ModelOptions& options, SubsystemKind kind, const PelvisFeatures& pelvis,
                    const Eigen::Vector3d& neck, Eigen::Ref<Eigen::VectorXd> u);

// The pelvis height (m) the models were identified around: the mean of a "height" input (SP's,
// else the left leg's), else 1.05 leg lengths of the model's skeleton.
double NominalPelvisHeight(const WalkModel& model);

}  // namespace stride

#endif  // STRIDE_ENGINE_GAIT_INPUTS_H_
