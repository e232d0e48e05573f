// The streaming locomotion core: a walk made one model step at a time, for as long as it is
// driven, in the shape of mj_step(const Model&, Data&). An immutable LocomotionModel (built once
// from a WalkModel), a mutable CharacterState per walker, and
//
//   Step(model, &state, control, &recording)
//
// which advances the walker by one model step and appends to `recording` (a Walk, sampled and
// exported like any other) every key that has become final. The cascade of the paper runs in
// StepCascade, the one place it is written: SynthesizeWalk (a path walked once, baked) calls it
// too. A streamed key becomes final `lookahead` steps after the cascade made it: the grounding of
// the root needs three steps either side, and a foot's plant is the mean of its contact, so the
// longer the look ahead, the more of a contact the plant sees (SynthesizeWalk sees all of it).
// A control change reaches the cascade at once and the drawn pose `lookahead` steps later.
#ifndef STRIDE_ENGINE_LOCOMOTION_H_
#define STRIDE_ENGINE_LOCOMOTION_H_

#include <Eigen/Core>
#include <array>
#include <deque>
#include <string>
#include <vector>

#include "stride/engine/foot_plant.h"
#include "stride/engine/gait_inputs.h"
#include "stride/engine/skeleton.h"
#include "stride/engine/speed_profile.h"
#include "stride/engine/state_space_model.h"
#include "stride/engine/synthesizer.h"
#include "stride/engine/walk_model.h"

namespace stride {

// What is fixed for every walker of one model: the cascade, the standing pose, the floor.
// Holds a pointer to the WalkModel, which must outlive it (rebuild it when the model changes).
struct LocomotionModel {
  const WalkModel* model = nullptr;
  Cascade cascade;
  Pose standing;               // StandingPose, root at the pelvis height
  double pelvis_height = 0.0;  // NominalPelvisHeight
  double toe_floor = 0.03;     // toe joint height when planted
  double ankle_floor = 0.1;    // ankle height of a flat foot (heel strike), from the mean pose
  std::array<double, 2> leg_length{0.0, 0.0};  // thigh + shank, left and right
  int samples_per_stride = 32;                 // canonical gait time (0: real time)
  int preroll = 64;  // cascade steps run before a walk's first key (two strides)
  // Per subsystem (SubsystemNames() order), its matrices stacked [A B; C D]: one product of it
  // with [x; u] gives [x'; y].
  std::array<Eigen::MatrixXd, 7> stacked;
  // The model step (seconds) at a walking speed: one stride's samples at the model's cadence.
  double StepSeconds(double speed) const;
  double min_speed = 0.5, max_speed = 2.0;  // the cadence relation's range, m/s
};

// False, with `error`, when the model lacks a subsystem of the cascade or is inconsistent.
bool BuildLocomotion(const WalkModel& model, LocomotionModel* out, std::string* error);

// What one model step needs from whatever moves the walker (a path follower, steering).
struct StepInput {
  double time = 0.0;                                 // seconds since the walk began: the key's time
  double dt = 0.0;                                   // seconds of this model step
  double arc = 0.0;                                  // metres walked
  Eigen::Vector2d ground = Eigen::Vector2d::Zero();  // main path point (x, z)
  double heading = 0.0;                              // its yaw, radians
  double speed = 1.3;                                // the gait speed the models are driven at, m/s
  double turn_rate = 0.0;    // yaw rate, rad/s (a model with the turn input reads it)
  double walk_weight = 1.0;  // 1 walking, 0 standing
};

// The cascade's state for n walkers of one model, a column each (structure of arrays): every
// subsystem's state and last output, the oscillator one step ahead (for the central difference of
// the sway), and the scratch of a step, so that a step is one matrix-matrix product per subsystem
// (C X + D U and A X + B U) over all of them. A walker alone is one column (a CharacterState
// holds one); a crowd holds all of its walkers in one. A step allocates nothing; sizing it for
// another n does.
struct CascadeState {
  // Per subsystem, SubsystemNames() order (sp, five chains, oscillator).
  std::array<Eigen::MatrixXd, 7> x;            // states, order x n
  std::array<Eigen::MatrixXd, 7> y;            // last outputs (absolute), outputs x n
  std::array<Eigen::VectorXd, 7> x_reference;  // where a blown-up state is reset to
  Eigen::ArrayXXi reset_count;                 // 7 x n: steps reset to the reference
  Eigen::MatrixXd x_cur, x_next;               // oscillator state now and one step ahead
  Eigen::Matrix3Xd sway_prev, sway_cur, sway_next;
  Eigen::Array<long, Eigen::Dynamic, 1> steps;  // cascade steps made (pre-roll included)
  // Scratch of a step, per subsystem: [x; u] (the state and the input of each walker; the input
  // written absolute, made a deviation from the mean for the product) and [x'; y]; the pelvis
  // features of each walker.
  std::array<Eigen::MatrixXd, 7> xu, xy;
  std::vector<PelvisFeatures> features;

  int size() const { return static_cast<int>(steps.size()); }
  int resets() const;               // all subsystems, all walkers
  int resets(int subsystem) const;  // one subsystem, all walkers
};

// Copies walker `from` of `a` into column `to` of `b` (of the same model and size), and back: an
// N-walker Step gathers its walkers' cascades into one state and gives them back after.
void CopyCascadeColumn(const CascadeState& a, int from, CascadeState* b, int to);

// Sets the cascade of one walker at rest (`state` becomes one column), the oscillator
// `start_step` steps along its cycle less the pre-roll (a continued walk keeps its gait phase),
// then runs the pre-roll with `first`.
void InitCascade(const LocomotionModel& model, long start_step, const StepInput& first,
                 CascadeState* state);
// The same for n walkers in one state: walker i starts start_steps[i] along, its pre-roll on
// firsts[i] (the pre-roll's steps made for all together).
void InitCascades(const LocomotionModel& model, int n, const long* start_steps,
                  const StepInput* firsts, CascadeState* state);

// One model step of the cascade: SP -> pelvis rotation -> legs and spine -> neck -> arms, the
// pose blended with standing by the walk weight. Writes the key's time, arc, weight, ground,
// heading and pose (root at the nominal pelvis height plus the sway: not yet grounded; no
// contacts or locks). Never allocates. For a state of one walker.
void StepCascade(const LocomotionModel& model, const StepInput& in, CascadeState* state,
                 WalkKey* key);

// The same step for every walker of `state` in one call: walker i steps with in[i] into *keys[i],
// each subsystem's products made for all of them at once. This is the cascade's one
// implementation (StepCascade is it with one walker); walker i's key is what StepCascade would
// make, to the rounding of the products' order. With `keys` null, no pose is made: the outputs
// are in state->y (and the sway of the step in state->sway_prev), for a caller that makes its
// own (a crowd's, in single precision for the GPU).
void StepCascades(const LocomotionModel& model, const StepInput* in, CascadeState* state,
                  WalkKey* const* keys);

// How far the lowest foot of `pose` is above its floor: its toe above the toe floor, or its ankle
// above the ankle floor (metres; negative when below). The grounding lowers the root by it,
// smoothed over a few steps (kGroundRadius either side, Gaussian of one step).
double GroundClearance(const LocomotionModel& model, const Pose& pose, WorldPose* scratch);
inline constexpr int kGroundRadius = 3;
double GroundWeight(int offset);  // the smoothing's weight of a key `offset` steps away

// What a walker is told. Steering: walk toward `heading` (radians, yaw; 0 is +z) at `speed`
// (m/s; under the model's slowest walking speed, slows to a stop and stands).
struct SteerControl {
  double heading = 0.0;
  double speed = 0.0;
};

// The path follower: the controller that walks a path, as SynthesizeWalk does (it runs it) and as
// a streamed walker does for as long as it is stepped (StepPath: a closed path for ever, with
// stop_at_end false). Each model step's input is a function of the time: the arc walked by then
// (the speeds along the path, slowed by the ramps from and to standing), the followed path there,
// its speed and turn rate.
class PathFollower {
 public:
  // False with `error` when the path cannot be walked or the options are not numbers; `messages`
  // (optional) gets what was changed (a speed clamped to the model's range, a walk cut short).
  bool Build(const LocomotionModel& model, const BezierPath& path, const SynthOptions& options,
             std::string* error, std::vector<std::string>* messages = nullptr);
  // The input of the model step that starts at time t and lasts `step` seconds.
  StepInput Input(double t, double step) const;
  // The model step that starts at time t: one step everywhere at one speed, else the cadence at
  // the speed where it starts.
  double StepAt(double t) const;
  double Distance(double t) const;           // metres walked by time t (from options.start_arc)
  double SpeedAt(double arc) const;          // the speed `arc` metres into the walk
  bool varying() const { return varying_; }  // the speed changes along the path
  double speed() const { return speed_; }    // the walk's speed (clamped), m/s
  double min_speed() const { return min_speed_; }
  double max_speed() const { return max_speed_; }
  double step() const { return step_; }          // the model step at speed()
  double duration() const { return duration_; }  // as SynthOptions says (an open path: to its end)
  const ArcLengthPath& arc() const { return arc_; }

 private:
  const LocomotionModel* model_ = nullptr;
  SynthOptions options_;
  ArcLengthPath arc_;
  FollowedPath followed_;
  SpeedProfile profile_;
  bool varying_ = false, stop_ = true, turn_input_ = false;
  double speed_ = 1.3, min_speed_ = 1.3, max_speed_ = 1.3, step_ = 0.03;
  double walk_from_ = 0.0, tb_ = 0.0, t_end_ = 0.0, duration_ = 0.0;
};

struct StreamOptions {
  // Steps between a key made and a key final (at least kGroundRadius + 3). The default, about a
  // third of a second, sees a contact as the swing foot's ramp in (kFootRampIn) begins and plants
  // the foot on the first part of its contact; a shorter one steers the foot on later.
  int lookahead = kFootRampIn + 5;
  // Steps of final keys the foot planner looks back over (a contact's start).
  int lookback = 48;
  double blend_seconds = 0.8;    // standing to walking and back
  double acceleration = 0.6;     // m/s^2, toward the asked speed
  double turn_time = 0.45;       // seconds: the yaw rate is the heading error over this ...
  double max_turn_rate = 1.8;    // ... at most this, rad/s
  double turn_smoothing = 0.25;  // seconds: the yaw rate's own lag (no kink when a key goes)
  bool foot_lock = true;
};

// One walker of the stream: where it is, how fast, its cascade, the keys not yet final.
struct CharacterState {
  Eigen::Vector2d ground = Eigen::Vector2d::Zero();  // (x, z)
  double heading = 0.0, turn_rate = 0.0;
  double speed = 1.3;  // gait speed, m/s (within the model's range)
  double ramp = 0.0;   // 0 standing .. 1 walking (the walk weight is its smooth step)
  double time = 0.0, arc = 0.0;
  CascadeState cascade;
  StreamOptions options;
  // Keys made, oldest first: final ones (kept for the planner's look back), then the rest.
  struct Pending {
    WalkKey key;
    double clearance = 0.0;
    double dt = 0.0;     // the model step that made it
    double speed = 0.0;  // and its gait speed
    bool grounded = false, final = false;
    // Per foot: the lock holds the toe on a plant on the floor (in its contact or letting go
    // after it), not steering it in the air before it lands.
    std::array<bool, 2> held{false, false};
    std::array<LegSample, 2> legs;
  };
  std::deque<Pending> keys;
  long made = 0;  // keys made since the start
  WorldPose scratch;
  // The foot planner's window and its plan, kept from step to step (a step allocates nothing
  // once they have grown).
  std::array<std::vector<LegSample>, 2> plan_legs;
  std::array<std::vector<char>, 2> plan_contacts;
  std::vector<FootLock> plan_locks;
};

// Starts a walker at `ground` heading `heading` (radians), standing (or walking at `speed` when
// `walking`), at time `start_time` (a recording that goes on from another keeps its clock).
// `recording` is reset to an empty walk of the model's skeleton with non-uniform key times.
bool StartCharacter(const LocomotionModel& model, const Eigen::Vector2d& ground, double heading,
                    double speed, bool walking, const StreamOptions& options, double start_time,
                    CharacterState* state, Walk* recording, std::string* error);

// One model step of a steered walker; keys that became final are appended to `recording`.
void Step(const LocomotionModel& model, CharacterState* state, const SteerControl& control,
          Walk* recording);

// A walker stepped by the caller's own inputs (a path follower): one cascade step with `in`.
void StepWith(const LocomotionModel& model, CharacterState* state, const StepInput& in,
              Walk* recording);

// A walker on a path: StartOnPath puts it at the path's start (standing, or walking when the
// options do not stand at the ends) with the cascade started as SynthesizeWalk starts it; each
// StepPath makes one model step of the follower's input at the walker's time. On a closed path
// with stop_at_end false it walks for ever; the caller drops the recording's old keys.
bool StartOnPath(const LocomotionModel& model, const PathFollower& follower,
                 const StreamOptions& options, long start_step, CharacterState* state,
                 Walk* recording, std::string* error);
void StepPath(const LocomotionModel& model, const PathFollower& follower, CharacterState* state,
              Walk* recording);

// Every key still pending becomes final (the end of a walk: the grounding and the planner see
// only what there is).
void Flush(const LocomotionModel& model, CharacterState* state, Walk* recording);

// What an N-walker Step gathers its walkers into (scratch: a step allocates nothing while the
// number of walkers stays the same).
struct StepBatch {
  CascadeState cascade;
  std::vector<StepInput> inputs;
  std::vector<WalkKey*> keys;
  std::vector<CharacterState*> characters;
  std::vector<Walk*> recordings;
};

// N walkers in one call (each its own control); recordings[i] gets walker i's final keys. The
// cascade runs for all of them together (StepCascades, gathered into `batch`); the grounding and
// the foot planner per walker. Each walker steps as it would alone, to the products' rounding.
void Step(const LocomotionModel& model, int n, CharacterState* const* states,
          const SteerControl* controls, Walk* const* recordings, StepBatch* batch);
void Step(const LocomotionModel& model, std::vector<CharacterState>* states,
          const std::vector<SteerControl>& controls, std::vector<Walk>* recordings,
          StepBatch* batch);

// The steering controller's part of a walker alone, without its cascade: what PredictTrack and a
// crowd's planner roll forward.
struct SteerMotion {
  Eigen::Vector2d ground;
  double heading, turn_rate, speed, ramp, time, arc;
};
SteerMotion MotionOf(const CharacterState& state);
// Moves `motion` on by `dt` seconds under `control`, as Step moves a walker (dt <= 0: the model
// step at its speed; a longer dt is a coarser prediction of the same motion).
void AdvanceMotion(const LocomotionModel& model, const StreamOptions& options,
                   const SteerControl& control, double dt, SteerMotion* motion);

// The ground track the walker would follow for `seconds` under `control` from its newest key
// (the steering's look ahead, for drawing): points (x, z) every `spacing` seconds.
void PredictTrack(const LocomotionModel& model, const CharacterState& state,
                  const SteerControl& control, double seconds, double spacing,
                  std::vector<Eigen::Vector2d>* track);

}  // namespace stride

#endif  // STRIDE_ENGINE_LOCOMOTION_H_
