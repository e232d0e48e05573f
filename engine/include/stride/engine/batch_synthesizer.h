// Many characters walking at once: the same cascade as the synthesizer, for a crowd stepped
// together, so that each subsystem's matrix-vector products become one matrix-matrix product per
// step (single precision). Inputs are built by SubsystemInput, as the synthesizer does, for any
// input layout of the model file; the gait phase is read off each character's oscillator.
// Steady walking only (no blends, no foot locking; the feet are put on the floor step by step);
// each step gives every character's pose, its forward kinematics and the 23 skinning matrices.
#ifndef STRIDE_ENGINE_BATCH_SYNTHESIZER_H_
#define STRIDE_ENGINE_BATCH_SYNTHESIZER_H_

#include <Eigen/Core>
#include <array>
#include <string>
#include <vector>

#include "stride/engine/bezier_path.h"
#include "stride/engine/gait_inputs.h"
#include "stride/engine/mannequin.h"
#include "stride/engine/walk_model.h"

namespace stride {

// How a crowd stands along its path: in `lanes` side by side, `lane_spacing` metres apart (the
// path in the middle), spread along the path's length.
struct CrowdLayout {
  int lanes = 1;
  double lane_spacing = 0.9;
};

class BatchSynthesizer {
 public:
  // `count` characters spread along `path` (a closed path is walked round and round; at an open
  // path's end a character starts again at its start), each at a different point of its gait
  // cycle. Returns false with `error` on a bad model or path.
  bool Init(const WalkModel& model, const BezierPath& path, int count, double speed,
            std::string* error, const CrowdLayout& layout = CrowdLayout());
  // One model step for every character: cascade, FK, skinning matrices. Never allocates.
  void Step();
  int count() const { return count_; }
  double step_seconds() const { return dt_; }
  // Character-steps whose subsystem state or output was not finite or had blown up, each reset
  // to the subsystem's reference state (counted per subsystem, since Init).
  long model_resets() const;
  // Skinning matrices of character i after the last Step (column-major 4x4, 23 per character).
  const Eigen::Matrix4f* SkinningMatrices(int i) const { return &skin_[i * kNumJoints]; }
  // World position of joint j of character i.
  Eigen::Vector3f JointPosition(int i, int j) const { return pos_[i * kNumJoints + j]; }
  // Heading (yaw, radians) of character i after the last Step.
  double Heading(int i) const { return heading_[i]; }

 private:
  struct Block {
    Eigen::MatrixXf A, B, C, D;
    Eigen::VectorXf u_mean, y_mean;
    Eigen::MatrixXf X, Xn, U, Y;  // states, inputs, outputs: one column per character
    Eigen::VectorXf x0;           // reference state
    long resets = 0;
    std::vector<int> joints;
  };
  void InitBlock(const Subsystem& s, Block* b, bool oscillator);
  static void Run(Block* b);
  void PhaseOf(int i, double* phase) const;
  void StepModels(bool advance);  // one step; `advance` false: the path position stays

  int count_ = 0;
  double dt_ = 0.0, speed_ = 0.0, height_ = 0.0, phase_step_ = 0.0;
  ModelOptions options_;
  Eigen::MatrixXf readout_;                 // the oscillator's phase readout (2 x order)
  std::vector<double> phase_, next_phase_;  // gait phase of each character, now and next step
  Eigen::VectorXd u_[3];                    // scratch inputs: sp, pelvis-driven, neck-driven
  int neck_row_ = 0;
  ArcLengthPath path_;
  FollowedPath followed_;  // what the characters walk (as the synthesizer)
  Skeleton skeleton_;
  std::array<Eigen::Matrix4f, kNumJoints> inverse_bind_;
  Block sp_, legs_[2], spine_, arms_[2], osc_;
  Eigen::MatrixXf sway_prev_, sway_cur_;          // 3 x count
  std::vector<double> arc_, heading_, lateral_;   // per character: along, heading, lane offset
  float toe_floor_ = 0.03f, ankle_floor_ = 0.1f;  // the grounding's floors (LocomotionModel's)
  std::vector<float> lift_;                       // per character: the root's grounding, m
  std::vector<PelvisFeatures> features_;          // per character, this step
  std::vector<Eigen::Quaternionf> local_;         // count x 23
  std::vector<Eigen::Vector3f> pos_;
  std::vector<Eigen::Matrix4f> skin_;
};

}  // namespace stride

#endif  // STRIDE_ENGINE_BATCH_SYNTHESIZER_H_
