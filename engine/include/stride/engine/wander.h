// A crowd wandering a region without walking through each other. Each walker is a streamed
// CharacterState (its own speed, cadence, foot locks) steered toward goals of its own in a disk.
// Every `replan` seconds a walker chooses its steering control by rolling its motion forward
// (AdvanceMotion, no cascade) under a few dozen candidates (headings about the way to its goal, at
// its own speed, the slowest walking speed, or a stop) for `horizon` seconds, against the tracks
// the other walkers planned and the obstacles' tracks; it keeps the candidate that stays
// `clearance` from all of them and is nearest its goal and speed and least near the others, or,
// when none is clear, the one whose conflicts come last and go least deep (and plans again at
// the next plan step). Walkers plan in turn, so that a later plan keeps clear of the
// earlier ones (prioritised planning); a stopped walker starts again once a way is clear.
#ifndef STRIDE_ENGINE_WANDER_H_
#define STRIDE_ENGINE_WANDER_H_

#include <Eigen/Core>
#include <array>
#include <string>
#include <vector>

#include "stride/engine/locomotion.h"
#include "stride/engine/mannequin.h"

namespace stride {

// The mannequin's width across the shoulders with its arms, metres: two walkers' hips closer than
// this would put one body through the other.
inline constexpr double kBodyWidth = 0.5;

struct WanderOptions {
  Eigen::Vector2d center = Eigen::Vector2d::Zero();  // the region: a disk (x, z)
  double radius = 6.0;                               // metres
  double speed = 1.3;      // m/s: the walkers' own speeds spread 10 % about it
  double clearance = 0.8;  // metres between two hips that the plans keep (kBodyWidth + margin)
  double horizon = 3.0;    // seconds a plan looks ahead
  double replan = 0.25;    // seconds between a walker's plans
  double plan_step = 0.1;  // seconds between the points of a rolled-out track
  unsigned seed = 1;       // the start places, goals and speeds
  StreamOptions stream;    // each walker's stream
};

// A point of a track: where something is at a time of the crowd's clock.
struct TrackPoint {
  double time = 0.0;
  Eigen::Vector2d ground = Eigen::Vector2d::Zero();
};

class WanderCrowd {
 public:
  // `count` walkers placed apart in the region, and apart from the obstacles' tracks set before
  // (SetObstacles, on the clock from 0), standing, at the crowd's clock 0 (they set off
  // as their first plans say: a crowd starting at a run meets itself before it can turn). `model`
  // must outlive the crowd. False with `error` on a bad model or options.
  bool Init(const LocomotionModel& model, int count, const WanderOptions& options,
            std::string* error);
  // Things the walkers keep clear of (the viewer's own walker), as tracks on the crowd's clock
  // (a track holds its last point after its end); replaces the earlier ones. Kept by Init.
  void SetObstacles(const std::vector<std::vector<TrackPoint>>& tracks);
  // The clock moves on by `seconds`: every walker plans and steps until its recording reaches it,
  // then is posed there (foot locked), with its forward kinematics and skinning matrices.
  void Advance(double seconds);

  int count() const { return static_cast<int>(walkers_.size()); }
  double time() const { return clock_; }
  const WanderOptions& options() const { return options_; }
  const Pose& pose(int i) const { return walkers_[i].pose; }
  Eigen::Vector3f JointPosition(int i, int j) const {
    return walkers_[i].world.position[j].cast<float>();
  }
  // Column-major 4x4, kNumJoints per walker, as BatchSynthesizer's.
  const Eigen::Matrix4f* SkinningMatrices(int i) const { return walkers_[i].skin.data(); }
  double Heading(int i) const { return walkers_[i].heading; }
  Eigen::Vector2d Goal(int i) const { return walkers_[i].goal; }
  // Walker i's recording: its final keys of the last second or so (contacts, locks).
  const Walk& recording(int i) const { return walkers_[i].recording; }
  // The smallest distance between two walkers' hips, and between a walker's hips and an
  // obstacle, seen at the clock since Init (metres; infinite before there are two).
  double closest() const { return closest_; }
  double closest_to_obstacle() const { return closest_obstacle_; }
  // Plans made, and of them those that found no clear way (and took the latest conflict).
  long plans() const { return plans_; }
  long blocked_plans() const { return blocked_; }

 private:
  struct Walker {
    CharacterState state;
    Walk recording;
    SteerControl control;
    double preferred = 1.3;  // its own speed
    Eigen::Vector2d goal = Eigen::Vector2d::Zero();
    double goal_deadline = 0.0;
    double next_plan = 0.0;
    double plan_time = 0.0;              // the time of its track's first point
    std::vector<Eigen::Vector2d> track;  // its plan, every plan_step from plan_time
    Pose pose;
    WorldPose world;
    std::array<Eigen::Matrix4f, kNumJoints> skin;
    double heading = 0.0;
    bool blocked = false;
  };
  bool Plan(int i);  // true: no candidate was clear
  void NewGoal(Walker* w);
  double Uniform();  // [0, 1), the crowd's own generator (the same on every platform)
  Eigen::Vector2d TrackAt(const Walker& w, double t) const;
  static Eigen::Vector2d ObstacleAt(const std::vector<TrackPoint>& track, double t);

  const LocomotionModel* model_ = nullptr;
  WanderOptions options_;
  std::vector<Walker> walkers_;
  std::vector<std::vector<TrackPoint>> obstacles_;
  std::array<Eigen::Matrix4f, kNumJoints> inverse_bind_;
  double clock_ = 0.0;
  double closest_ = 0.0, closest_obstacle_ = 0.0;
  long plans_ = 0, blocked_ = 0;
  unsigned long long rng_ = 1;
  // Scratch of a plan: the positions at its steps of the walkers and obstacles near enough to
  // matter (steps per one), their clearances, and a candidate's track.
  std::vector<Eigen::Vector2d> others_;
  std::vector<double> other_clearance_;
  std::vector<Eigen::Vector2d> rollout_, best_;
};

}  // namespace stride

#endif  // STRIDE_ENGINE_WANDER_H_
