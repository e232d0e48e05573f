// The locomotion synthesizer: a path goes in, a full-body walk comes out. Per model step it takes
// the main path X-bar at the current arc length, adds the oscillation X-tilde of the identified
// autonomous model in the heading frame, and runs the cascade of the paper: SP -> pelvis rotation
// -> legs and spine -> neck -> arms. The models step at their own rate; Walk::Sample serves any
// display or export rate by slerp, then locks planted feet with two-bone leg IK.
#ifndef STRIDE_ENGINE_SYNTHESIZER_H_
#define STRIDE_ENGINE_SYNTHESIZER_H_

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <array>
#include <functional>
#include <string>
#include <vector>

#include "stride/engine/bezier_path.h"
#include "stride/engine/skeleton.h"
#include "stride/engine/walk_model.h"

namespace stride {

struct SynthOptions {
  double speed = 1.3;  // walking speed along the path, m/s (clamped to the model's range)
  // Slowing down in curves: the lateral acceleration (m/s^2) a curve may ask at most, so that
  // the speed there is at most sqrt(curve_accel / |curvature|); 0 walks curves at full speed.
  // With this or a path point's own speed (PathPoint::speed) the speed changes along the path,
  // by at most speed_accel m/s per second, and the cadence and stride with it (see
  // SpeedProfile); the walk's keys then each have their own time.
  double curve_accel = 0.0;
  double speed_accel = 0.5;
  double duration = 0.0;       // seconds; 0: an open path once, a closed path one lap
  double blend_seconds = 1.0;  // blend in from standing and out to standing (not identified)
  bool foot_lock = true;       // lock planted feet with two-bone IK
  bool stand_at_ends = true;   // false: steady walking from the first to the last frame
  bool stop_at_end = true;     // closed paths: false keeps walking to the last frame (no blend
                               // out), for a walk that another one continues
  double start_arc = 0.0;      // arc length where the walk starts, metres
  // Model steps the gait has already made (a walk continued from another): the oscillator starts
  // that many steps along its cycle, so that the gait phase goes on where the other walk was.
  long start_step = 0;
};

// One model step of a synthesized walk.
struct WalkKey {
  double time = 0.0;         // seconds from the start
  double arc = 0.0;          // arc length of the main path, metres
  double walk_weight = 1.0;  // 1 walking, 0 standing (the blend at the ends)
  Eigen::Vector3d ground = Eigen::Vector3d::Zero();  // main path point under the pelvis (y = 0)
  double heading = 0.0;                              // main path's yaw there, radians
  Pose pose;                                         // as the models give it (before foot locking)
  // Foot locking (left, right): planted toe position and the weight of the lock.
  std::array<Eigen::Vector3d, 2> lock_target{Eigen::Vector3d::Zero(), Eigen::Vector3d::Zero()};
  std::array<double, 2> lock_weight{0.0, 0.0};
  std::array<bool, 2> contact{false, false};
};

// A synthesized walk: model-rate keys and what is needed to sample it at any time.
struct Walk {
  Skeleton skeleton;
  std::vector<WalkKey> keys;
  double duration = 0.0;      // seconds
  double step_seconds = 0.0;  // real time of one model step while walking
  double speed = 0.0;         // after clamping, m/s (a path with its own speeds: the walk's
                              // speed where a point has none; see min_speed, max_speed)
  double min_speed = 0.0, max_speed = 0.0;  // the slowest and fastest the walk goes, m/s
  double stride_hz = 0.0;                   // from the model's cadence relation at that speed
  double distance = 0.0;                    // walked along the path, metres
  double toe_floor = 0.03;  // toe joint height when planted, metres (ground at y = 0)
  // Ankle height of a flat foot whose toe is on the toe floor (the mean pose's), metres.
  double ankle_floor = 0.1;
  bool foot_lock = true;
  // Keys every step_seconds from time 0 (a baked walk); false: each key at its own time, in
  // increasing order (a recording of the stream, whose step changes with the speed).
  bool uniform_steps = true;
  std::vector<std::string> messages;  // e.g. "speed clamped to ..."
  // Model steps whose state or output was not finite or had blown up, each reset to the
  // subsystem's reference state (all subsystems; each is also named in `messages`).
  int model_resets = 0;
  int steps() const { return static_cast<int>(keys.size()); }
  // The pose at time t (clamped to the keys' times): slerp between the bracketing keys, then foot
  // locking and ground clamping if foot_lock. Never allocates.
  void Sample(double t, Pose* pose) const;
  // Same without foot locking (for reports: "without locking").
  void SampleUnlocked(double t, Pose* pose) const;
  // The main path's point and heading at time t (the root motion of an in-place export).
  void SampleGround(double t, Eigen::Vector3d* ground, double* heading) const;
  // The walk's time span [0, duration] in `fps` frames: frame count of a sampled export.
  int FrameCount(double fps) const;
  // Arc length walked at time t (between keys, linear), and the first time the walk has walked
  // `arc` (the last key's time when it never does): a walk re-made at another speed goes on from
  // the same place.
  double ArcAt(double t) const;
  double TimeAtArc(double arc) const;
  // The key nearest time t (-1 for a walk without keys).
  int NearestKey(double t) const;
  // The foot locks at time t (left, right), as Sample blends them: weight 0..1 and planted toe.
  void SampleLocks(double t, std::array<double, 2>* weight,
                   std::array<Eigen::Vector3d, 2>* target) const;

 private:
  // The two keys around time t (clamped to the walk; NaN counts as 0) and the blend between them.
  void KeyBracket(double t, int* i, int* j, double* a) const;
};

// Synthesizes a walk along `path`. Returns false with `error` set when the model lacks a
// subsystem, the path cannot be walked (see ValidatePath) or the options are not numbers.
// `progress` (optional) gets a fraction in [0, 1].
// The width (metres) of the FollowedPath a walk at `speed` follows: half the Gaussian of the
// clips' heading low-pass (path_cutoff_hz), which turns a 90 degree corner in about two steps
// without shrinking a 3 m circle noticeably.
double FollowSigma(const WalkModel& model, double speed);

bool SynthesizeWalk(const WalkModel& model, const BezierPath& path, const SynthOptions& options,
                    Walk* walk, std::string* error,
                    const std::function<void(double)>& progress = nullptr);

// Two-bone IK on one leg (hip, knee, ankle joints given by the chain of the toe joint): moves the
// hip and knee so that the toe joint reaches `toe_target` while the foot keeps its world
// orientation. `world` must be FK of `pose`; it is updated. The knee turns about its flexion axis
// and bends forward, or, with `keep_knee_side`, to the side it is bent already when that is
// backwards by more than 10 degrees (a small correction of a pose that overextends the knee stays
// close to it; a nearly straight one bends forward). Near full reach the leg
// eases toward the target (soft IK) rather than snapping straight. Returns false when the toe
// ends more than 0.1 mm from the target (out of reach, or in that soft zone).
// `soft_from`: the fraction of the reach where the easing starts (0.97 for a stepping leg).
bool SolveLegIk(const Skeleton& skeleton, int toe_joint, const Eigen::Vector3d& toe_target,
                Pose* pose, WorldPose* world, bool keep_knee_side = false, double soft_from = 0.97);

// The mean pose of a model: every chain's mean output, pelvis in the heading frame; root at 0.
void MeanPose(const WalkModel& model, Pose* pose);

// Quiet standing for a model's skeleton: the mean pose with each leg solved so that its ankle
// is under its hip and its knee nearly straight (4 degrees), the feet flat (their mean-pose
// orientation) with the toes on the model's toe floor; `root` is the pelvis at that height.
void StandingPose(const WalkModel& model, Pose* pose);

}  // namespace stride

#endif  // STRIDE_ENGINE_SYNTHESIZER_H_
