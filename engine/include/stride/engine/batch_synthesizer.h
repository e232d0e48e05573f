// Many characters walking at once, for a crowd: each on a path of its own (or in lanes around
// one), at its own speed and point of its gait cycle. Their cascades run together in the
// streaming core's one cascade (StepCascades: each subsystem's products one matrix-matrix
// product over the characters); the inputs are SubsystemInput's, for any input layout of the
// model file. Steady walking only (no blends, no foot locking; the lowest foot is put on the
// floor step by step); each step gives every character's pose, its forward kinematics and the
// 23 skinning matrices (single precision, for the GPU).
#ifndef STRIDE_ENGINE_BATCH_SYNTHESIZER_H_
#define STRIDE_ENGINE_BATCH_SYNTHESIZER_H_

#include <Eigen/Core>
#include <array>
#include <memory>
#include <string>
#include <vector>

#include "stride/engine/bezier_path.h"
#include "stride/engine/locomotion.h"
#include "stride/engine/mannequin.h"
#include "stride/engine/walk_model.h"

namespace stride {

// How a crowd stands along its path: in `lanes` side by side, `lane_spacing` metres apart (the
// path in the middle), spread along the path's length.
struct CrowdLayout {
  int lanes = 1;
  double lane_spacing = 0.9;
  // Each character's speed: the crowd's times 1 + spread x one of -1, -1/2, 0, 1/2, 1 (five
  // speeds, so that the characters of each step together).
  double speed_spread = 0.0;
};

// One character of a crowd: the path it walks (a closed one round and round; at an open one's end
// it starts again at its start), where on it, how fast.
struct CrowdMember {
  int path = 0;            // index into the crowd's paths
  double lateral = 0.0;    // metres to the left of the path
  double start_arc = 0.0;  // metres along the path where it starts
  double speed = 1.3;      // m/s (clamped to the model's walking range)
  int start_step = 0;      // model steps along its gait cycle at the start (SynthOptions')
};

// `count` characters over paths of `lengths` metres: character i on path i mod P, the characters
// of one path in the layout's lanes around it and spread along it, each at a different point of
// its gait cycle (7 i mod the stride's samples steps along), at `speed` and the layout's spread.
std::vector<CrowdMember> SpreadCrowd(const std::vector<double>& lengths, int count, double speed,
                                     const CrowdLayout& layout, int samples_per_stride);

class BatchSynthesizer {
 public:
  // Each member on its own path. False with `error` on a bad model, path or member (a path index
  // out of range, a number that is not finite).
  bool Init(const WalkModel& model, const std::vector<BezierPath>& paths,
            const std::vector<CrowdMember>& members, std::string* error);
  // `count` characters in lanes around `path` (SpreadCrowd on one path): character i starts at
  // arc L i / count, (7 i mod the stride's samples) steps along its cycle.
  bool Init(const WalkModel& model, const BezierPath& path, int count, double speed,
            std::string* error, const CrowdLayout& layout = CrowdLayout());
  // One model step for every character (each its own step: the cadence at its speed). Allocates
  // nothing once the first has run.
  void Step();
  // Every character on by whole model steps of its own, until its clock has caught up with the
  // crowd's, `seconds` on (at most `max_steps` each: a long frame is not a leap). Characters of one
  // speed share a model step and step together.
  void Advance(double seconds, int max_steps = 4);
  int count() const { return static_cast<int>(walkers_.size()); }
  double time() const { return time_; }  // the crowd's clock (Advance), seconds
  // The model step of character i (seconds) and its speed along its path (m/s).
  double step_seconds(int i = 0) const { return walkers_[i].input.dt; }
  double speed(int i) const { return walkers_[i].speed; }
  // The speed its models are driven at in its next step: its own over the ground (m/s), under
  // speed(i) where its followed path cuts a corner and in a lane on the inside of a curve.
  double gait_speed(int i) const { return walkers_[i].input.speed; }
  // Character-steps whose subsystem state or output was not finite or had blown up, each reset
  // to the subsystem's reference state (counted per subsystem, since Init).
  long model_resets() const;
  // Skinning matrices of character i after the last Step (column-major 4x4, 23 per character).
  const Eigen::Matrix4f* SkinningMatrices(int i) const { return &skin_[i * kNumJoints]; }
  // World position of joint j of character i.
  Eigen::Vector3f JointPosition(int i, int j) const { return pos_[i * kNumJoints + j]; }
  // Heading (yaw, radians) of character i after the last Step.
  double Heading(int i) const { return walkers_[i].heading; }

 private:
  struct Route {
    ArcLengthPath arc;
    std::vector<FollowedPath> followed;  // one per distinct speed on it
    std::vector<double> speeds;
  };
  struct Walker {
    StepInput input;  // of its next step
    int route = 0, followed = 0;
    double lateral = 0.0, heading = 0.0;
    double speed = 0.0;  // along its route, m/s (its gait speed is its own over the ground)
    float lift = 0.0f;  // the root's grounding, m
  };
  // The walkers of one speed: one model step, stepped together, their cascades in one state.
  struct Group {
    double speed = 0.0, dt = 0.0, clock = 0.0;
    std::vector<int> walkers;
    CascadeState cascade;           // a column per walker
    std::vector<StepInput> inputs;  // of the step being made
  };
  void KeyOf(const Group& g, int k);     // walker k of g's pose from its cascade's outputs
  void PoseOf(int i);                    // FK, grounding and skinning of walker i's pose
  void NextInput(Walker* w, bool move);  // walker w's next step's input (moved along its path)
  void StepGroup(Group* g);

  std::shared_ptr<const WalkModel> model_;  // the copy the locomotion model points into
  LocomotionModel loco_;
  std::vector<Route> routes_;
  std::vector<Walker> walkers_;
  std::vector<Group> groups_;
  double time_ = 0.0;
  std::array<Eigen::Matrix4f, kNumJoints> inverse_bind_;
  std::array<Eigen::Vector3f, kNumJoints> offsets_;
  std::vector<Eigen::Quaternionf> local_;  // count x 23: each walker's pose
  std::vector<Eigen::Vector3f> root_;      // and its root (not grounded)
  std::vector<Eigen::Vector3f> pos_;
  std::vector<Eigen::Matrix4f> skin_;
};

}  // namespace stride

#endif  // STRIDE_ENGINE_BATCH_SYNTHESIZER_H_
