#include "stride/engine/locomotion.h"

#include <algorithm>
#include <cassert>
#include <cmath>

#include "stride/engine/exp_map.h"

namespace stride {

namespace {

constexpr double kTwoPi = 6.283185307179586;
constexpr int kToes[2] = {kLeftToeJoint, kRightToeJoint};
constexpr int kOsc = 6;  // the oscillator's index in the cascade
// An output this far from the mean (radians, or metres for the oscillator) is a blow-up.
constexpr double kBlownUp = 100.0;

void InitRunner(const Subsystem& s, bool oscillator, CascadeState::Runner* r) {
  r->state.Reset(s.model);
  if (oscillator && s.reference_state.size() == s.order()) {
    r->state.x = s.reference_state;
  } else if (s.state_mean.size() == s.order()) {
    r->state.x = s.state_mean;
  }
  r->x_reference = r->state.x;
  r->u.setZero(s.model.inputs());
  r->y.setZero(s.model.outputs());
  r->resets = 0;
}

// Steps with the absolute input `u` already written; y becomes absolute. A step that leaves the
// finite numbers, or whose output strays absurdly far from the mean (an unstable model, a NaN
// input), resets the state to its reference and gives the mean output, and is counted.
void Run(const Subsystem& s, CascadeState::Runner* r) {
  assert(r->u.size() == s.model.inputs() && "input size is not the model's");
  if (r->u.size() > 0) r->u -= s.input_mean;
  const bool finite = Step(s.model, &r->state, r->u, r->y);
  if (!finite || !r->y.allFinite() || r->y.cwiseAbs().maxCoeff() > kBlownUp) {
    r->state.x = r->x_reference;
    r->y.setZero();
    ++r->resets;
  }
  r->y += s.output_mean;
}

void AdvanceOscillator(const LocomotionModel& m, CascadeState* c) {
  CascadeState::Runner& osc = c->runners[kOsc];
  c->sway_prev = c->sway_cur;
  c->sway_cur = c->sway_next;
  c->x_cur = c->x_next;
  c->x_next = osc.state.x;
  Run(*m.cascade.subsystems[kOsc], &osc);
  c->sway_next = osc.y.head<3>();
}

double SmoothStep(double x) {
  x = std::clamp(x, 0.0, 1.0);
  return x * x * (3.0 - 2.0 * x);
}

}  // namespace

double LocomotionModel::StepSeconds(double speed) const {
  double hz = model->cadence.StrideFrequency(std::clamp(speed, min_speed, max_speed));
  if (!(hz > 0.2 && hz < 5.0)) hz = 0.9;
  return samples_per_stride > 0 ? 1.0 / (hz * samples_per_stride) : 1.0 / model->options.rate_hz;
}

int CascadeState::resets() const {
  int n = 0;
  for (const Runner& r : runners) n += r.resets;
  return n;
}

bool BuildLocomotion(const WalkModel& model, LocomotionModel* out, std::string* error) {
  std::string dummy;
  if (error == nullptr) error = &dummy;
  LocomotionModel m;
  m.model = &model;
  if (!FindCascade(model, &m.cascade, error)) return false;
  m.pelvis_height = NominalPelvisHeight(model);
  m.toe_floor = model.toe_floor_height;
  m.samples_per_stride = model.options.samples_per_stride;
  m.preroll = 2 * (m.samples_per_stride > 0 ? m.samples_per_stride
                                            : static_cast<int>(std::lround(model.options.rate_hz)));
  m.min_speed = model.cadence.min_speed;
  m.max_speed = model.cadence.max_speed;
  StandingPose(model, &m.standing);
  // The ankle's floor: its height above the toe's in the mean pose (foot flat), above the toe's
  // floor.
  Pose mean;
  MeanPose(model, &mean);
  mean.root = Eigen::Vector3d(0.0, m.pelvis_height, 0.0);
  WorldPose world;
  ForwardKinematics(model.skeleton, mean, &world);
  m.ankle_floor = 1e300;
  for (int foot = 0; foot < 2; ++foot) {
    const int toe = kToes[foot];
    m.ankle_floor = std::min(m.ankle_floor,
                             m.toe_floor + world.position[toe - 1].y() - world.position[toe].y());
    m.leg_length[foot] =
        model.skeleton.offsets[toe - 2].norm() + model.skeleton.offsets[toe - 1].norm();
  }
  *out = std::move(m);
  return true;
}

void InitCascade(const LocomotionModel& m, long start_step, const StepInput& first,
                 CascadeState* c) {
  const auto& subs = m.cascade.subsystems;
  for (int i = 0; i < 7; ++i) InitRunner(*subs[i], i == kOsc, &c->runners[i]);
  // The driven models run for the pre-roll before the first key, so that their states have left
  // the prior mean and follow the gait; the oscillator starts as many steps earlier, and further
  // on by start_step (a continued walk keeps its gait phase).
  CascadeState::Runner& osc = c->runners[kOsc];
  {
    const long period = m.samples_per_stride > 0 ? m.samples_per_stride : 1000000;
    const long start = start_step > 0 ? start_step % period : 0;
    const long advance = ((start - m.preroll) % period + period) % period;
    for (long i = 0; i < advance; ++i) osc.state.x = subs[kOsc]->model.A * osc.state.x;
  }
  // The oscillator runs one step ahead for a central difference of the sway; the gait phase
  // comes from its own state (the quantity the models were identified with, read off the pelvis).
  c->x_cur = osc.state.x;
  Run(*subs[kOsc], &osc);
  c->sway_cur = osc.y.head<3>();
  c->x_next = osc.state.x;
  Run(*subs[kOsc], &osc);
  c->sway_next = osc.y.head<3>();
  c->sway_prev = c->sway_cur - (c->sway_next - c->sway_cur);
  c->steps = 0;
  WalkKey scratch;
  for (int k = 0; k < m.preroll; ++k) StepCascade(m, first, c, &scratch);
}

void StepCascade(const LocomotionModel& m, const StepInput& in, CascadeState* c, WalkKey* key) {
  const auto& subs = m.cascade.subsystems;
  const ModelOptions& mo = m.model->options;
  auto& r = c->runners;
  key->time = in.time;
  key->arc = in.arc;
  key->walk_weight = std::clamp(in.walk_weight, 0.0, 1.0);
  key->ground = Eigen::Vector3d(in.ground.x(), 0.0, in.ground.y());
  key->heading = in.heading;
  key->contact = {false, false};
  key->lock_weight = {0.0, 0.0};
  // Inputs of steady walking at the gait speed (the models never see a standing start).
  PelvisFeatures f;
  const double dt = in.dt > 0.0 ? in.dt : m.StepSeconds(in.speed);
  f.velocity = Eigen::Vector3d(0.0, 0.0, in.speed) + (c->sway_next - c->sway_prev) / (2.0 * dt);
  f.height = m.pelvis_height + c->sway_cur.y();
  if (!OscillatorPhase(*subs[kOsc], c->x_cur, &f.phase))
    f.phase = kTwoPi * c->steps / std::max(m.samples_per_stride, 1);
  f.speed = in.speed;
  f.turn_rate = in.turn_rate;
  const Eigen::Vector3d no_neck = Eigen::Vector3d::Zero();
  [[maybe_unused]] bool ok = SubsystemInput(mo, SubsystemKind::kSp, f, no_neck, r[0].u);
  assert(ok && "SP's input size is not the layout of its model options");
  Run(*subs[0], &r[0]);
  f.rotation = r[0].y.head<3>();
  for (int i = 1; i <= 3; ++i) {
    ok = SubsystemInput(mo, SubsystemKind::kPelvisDriven, f, no_neck, r[i].u);
    assert(ok && "a pelvis-driven input size is not the layout of the model options");
    Run(*subs[i], &r[i]);
  }
  const Eigen::Vector3d neck = r[3].y.segment<3>(m.cascade.neck_row);
  for (int i = 4; i <= 5; ++i) {
    ok = SubsystemInput(mo, SubsystemKind::kNeckDriven, f, neck, r[i].u);
    assert(ok && "an arm's input size is not the layout of the model options");
    Run(*subs[i], &r[i]);
  }
  // The pose: chains' joint rotations, pelvis in the world, blended with standing.
  const Eigen::Quaterniond heading = QuatFromYaw(in.heading);
  const double ww = key->walk_weight;
  std::array<Eigen::Quaterniond, kNumJoints> walking;
  for (auto& q : walking) q.setIdentity();
  walking[0] = heading * QuatFromExpMap(f.rotation);
  for (int i = 1; i <= 5; ++i) {
    const std::vector<int>& joints = subs[i]->joints;
    for (size_t j = 0; j < joints.size(); ++j)
      walking[joints[j]] = QuatFromExpMap(r[i].y.segment<3>(3 * j));
  }
  for (int j = 0; j < kNumJoints; ++j) {
    const Eigen::Quaterniond stand = j == 0 ? heading * m.standing.local[0] : m.standing.local[j];
    key->pose.local[j] = stand.slerp(ww, walking[j]).normalized();
  }
  key->pose.root =
      Eigen::Vector3d(in.ground.x(), m.pelvis_height, in.ground.y()) + ww * (heading * c->sway_cur);
  AdvanceOscillator(m, c);
  ++c->steps;
}

double GroundClearance(const LocomotionModel& m, const Pose& pose, WorldPose* world) {
  ForwardKinematics(m.model->skeleton, pose, world);
  double clearance = 1e300;
  for (int toe : kToes)
    clearance = std::min({clearance, world->position[toe].y() - m.toe_floor,
                          world->position[toe - 1].y() - m.ankle_floor});
  return clearance;
}

double GroundWeight(int offset) { return std::exp(-0.5 * offset * offset); }

bool StartCharacter(const LocomotionModel& m, const Eigen::Vector2d& ground, double heading,
                    double speed, bool walking, const StreamOptions& options, double start_time,
                    CharacterState* s, Walk* recording, std::string* error) {
  std::string dummy;
  if (error == nullptr) error = &dummy;
  if (m.model == nullptr) {
    *error = "the locomotion model is not built";
    return false;
  }
  if (!ground.allFinite() || !std::isfinite(heading) || !std::isfinite(speed) ||
      !std::isfinite(start_time)) {
    *error = "a walker's start (place, heading, speed, time) must be finite numbers";
    return false;
  }
  s->options = options;
  s->options.lookahead = std::max(options.lookahead, kGroundRadius + 3);
  s->options.lookback = std::max(options.lookback, 8);
  s->ground = ground;
  s->heading = heading;
  s->turn_rate = 0.0;
  s->speed = std::clamp(speed, m.min_speed, m.max_speed);
  s->ramp = walking ? 1.0 : 0.0;
  s->time = start_time;
  s->arc = 0.0;
  s->keys.clear();
  s->made = 0;
  StepInput first;
  first.time = start_time;
  first.dt = m.StepSeconds(s->speed);
  first.ground = ground;
  first.heading = heading;
  first.speed = s->speed;
  first.walk_weight = SmoothStep(s->ramp);
  InitCascade(m, 0, first, &s->cascade);
  Walk w;
  w.skeleton = m.model->skeleton;
  w.toe_floor = m.toe_floor;
  w.foot_lock = options.foot_lock;
  w.uniform_steps = false;
  w.speed = w.min_speed = w.max_speed = s->speed;
  w.stride_hz = m.model->cadence.StrideFrequency(s->speed);
  w.step_seconds = first.dt;
  w.duration = start_time;
  *recording = std::move(w);
  return true;
}

namespace {

// The key at `i` becomes final: its foot locks from the planner run over the keys around it (the
// look back and what is grounded ahead); a plant already holding a foot keeps its place.
void Finalize(const LocomotionModel& m, CharacterState* s, size_t i, size_t grounded_end,
              bool flush, Walk* recording) {
  CharacterState::Pending& p = s->keys[i];
  if (s->options.foot_lock) {
    const size_t from = i > static_cast<size_t>(s->options.lookback) ? i - s->options.lookback : 0;
    std::vector<LegSample>& legs = s->plan_legs;
    std::vector<FootLock>& locks = s->plan_locks;
    legs.resize(grounded_end - from);
    // The planner sees the keys up to grounded_end: a contact counts from its third frame, so
    // the ramp in starts at most that far ahead of a contact it sees (a foot steered onto a
    // plant it has not seen yet would jump onto it). Flushing, no more keys come.
    const int seen = flush ? kFootRampIn : static_cast<int>(grounded_end - i) - 3;
    // The steps out of and into standing (PlanFootLocks' stands_at_start, stands_at_end) span
    // a stride or so of keys: they are planned only where the planner sees two strides ahead
    // (a look ahead that long, or the stream flushed), so that they are seen whole (keys made
    // final before would be half stepped, half not: a jump). The window starts standing when
    // it holds the walk's first key and the walker started standing, and ends standing when
    // the walker stands at the newest key it has grounded.
    const bool whole =
        flush || grounded_end - i >= 2 * static_cast<size_t>(std::max(m.samples_per_stride, 1));
    const bool starts = whole && from == 0 && s->made == static_cast<long>(s->keys.size()) &&
                        s->keys[0].key.walk_weight <= 1e-9;
    const bool ends = whole && s->keys[grounded_end - 1].key.walk_weight <= 1e-9;
    for (int foot = 0; foot < 2; ++foot) {
      for (size_t k = from; k < grounded_end; ++k) legs[k - from] = s->keys[k].legs[foot];
      const double dt = s->keys[i].dt;
      PlanFootLocks(legs, m.leg_length[foot], dt > 0 ? dt : m.StepSeconds(s->speed), s->speed,
                    m.toe_floor, 1.0, &locks, std::min(kFootRampIn, seen), starts, ends);
      const FootLock& lock = locks[i - from];
      p.key.contact[foot] = lock.contact;
      p.key.lock_weight[foot] = lock.weight;
      p.key.lock_target[foot] = lock.target;
      // The plant decided when the foot came down holds while it holds: the planner, seeing more
      // of the contact now, would move it (a foot sliding under a held toe). Before that the foot
      // is in the air, steered onto the plant as the planner sees it.
      bool same = false;
      if (i > 0 && s->keys[i - 1].held[foot] && lock.weight > 0.0 && !lock.steer) {
        const Eigen::Vector3d& held = s->keys[i - 1].key.lock_target[foot];
        same = (held - lock.target).norm() < 0.10;
        if (same) p.key.lock_target[foot] = held;
      }
      p.held[foot] = lock.weight > 0.0 && !lock.steer && (lock.contact || same);
    }
  }
  p.final = true;
  recording->keys.push_back(p.key);
  recording->duration = p.key.time;
  recording->distance = p.key.arc;
}

void Advance(const LocomotionModel& m, CharacterState* s, bool flush, Walk* recording) {
  // Ground every key with its three neighbours each side made (all of them when flushing).
  const size_t n = s->keys.size();
  size_t grounded_end = 0;
  for (size_t i = 0; i < n; ++i) {
    CharacterState::Pending& p = s->keys[i];
    if (!p.grounded && (flush || i + kGroundRadius < n)) {
      double sum = 0.0, weight = 0.0;
      const size_t a = i >= static_cast<size_t>(kGroundRadius) ? i - kGroundRadius : 0;
      const size_t b = std::min(n - 1, i + kGroundRadius);
      for (size_t k = a; k <= b; ++k) {
        const double g = GroundWeight(static_cast<int>(k) - static_cast<int>(i));
        sum += g * s->keys[k].clearance;
        weight += g;
      }
      // A walk that starts here has no keys before its first: the baked walk's grounding also
      // sees only what there is.
      p.key.pose.root.y() -= sum / weight;
      ForwardKinematics(m.model->skeleton, p.key.pose, &s->scratch);
      for (int foot = 0; foot < 2; ++foot) {
        const int toe = kToes[foot];
        p.legs[foot] = {s->scratch.position[toe - 3], s->scratch.position[toe - 1],
                        s->scratch.position[toe], p.dt, p.speed};
      }
      p.grounded = true;
    }
    if (p.grounded) grounded_end = i + 1;
  }
  // Keys `lookahead` steps behind the newest become final.
  const size_t ahead = flush ? 0 : static_cast<size_t>(s->options.lookahead);
  for (size_t i = 0; i < grounded_end; ++i) {
    if (s->keys[i].final || i + ahead >= n) continue;
    Finalize(m, s, i, grounded_end, flush, recording);
  }
  // Forget final keys the planner no longer looks back over (kept: the look back and the
  // grounding's radius).
  const size_t keep = static_cast<size_t>(s->options.lookback) + kGroundRadius + 1;
  size_t final_count = 0;
  while (final_count < s->keys.size() && s->keys[final_count].final) ++final_count;
  while (final_count > keep) {
    s->keys.pop_front();
    --final_count;
  }
}

}  // namespace

void StepWith(const LocomotionModel& m, CharacterState* s, const StepInput& in, Walk* recording) {
  s->keys.emplace_back();
  CharacterState::Pending& p = s->keys.back();
  StepCascade(m, in, &s->cascade, &p.key);
  p.dt = in.dt > 0.0 ? in.dt : m.StepSeconds(in.speed);
  p.speed = in.speed;
  p.clearance = GroundClearance(m, p.key.pose, &s->scratch);
  ++s->made;
  recording->model_resets = s->cascade.resets();
  Advance(m, s, false, recording);
}

bool StartOnPath(const LocomotionModel& m, const PathFollower& follower,
                 const StreamOptions& options, long start_step, CharacterState* s, Walk* recording,
                 std::string* error) {
  const double step = follower.StepAt(0.0);
  const StepInput first = follower.Input(0.0, step);
  if (!StartCharacter(m, first.ground, first.heading, first.speed, first.walk_weight >= 1.0,
                      options, 0.0, s, recording, error))
    return false;
  // The cascade as SynthesizeWalk starts it: the pre-roll on the path's first input, the gait
  // `start_step` steps along.
  InitCascade(m, start_step, first, &s->cascade);
  recording->step_seconds = follower.step();
  recording->speed = follower.speed();
  recording->min_speed = follower.min_speed();
  recording->max_speed = follower.max_speed();
  return true;
}

void StepPath(const LocomotionModel& m, const PathFollower& follower, CharacterState* s,
              Walk* recording) {
  const double step = follower.StepAt(s->time);
  const StepInput in = follower.Input(s->time, step);
  s->time += step;
  s->ground = in.ground;
  s->heading = in.heading;
  s->speed = in.speed;
  s->arc = in.arc;
  s->ramp = in.walk_weight;
  StepWith(m, s, in, recording);
  recording->distance = recording->keys.empty() ? 0.0 : recording->keys.back().arc;
}

void Flush(const LocomotionModel& m, CharacterState* s, Walk* recording) {
  Advance(m, s, true, recording);
}

namespace {

void SetMotion(const SteerMotion& mo, CharacterState* s) {
  s->ground = mo.ground;
  s->heading = mo.heading;
  s->turn_rate = mo.turn_rate;
  s->speed = mo.speed;
  s->ramp = mo.ramp;
  s->time = mo.time;
  s->arc = mo.arc;
}

// The steering controller: from the walker's motion and the control, this step's input; then the
// motion moves on by the step.
StepInput SteerInput(const LocomotionModel& m, const StreamOptions& o, SteerMotion* s,
                     const SteerControl& control) {
  StepInput in;
  in.dt = m.StepSeconds(s->speed);
  in.time = s->time;
  in.arc = s->arc;
  in.ground = s->ground;
  in.heading = s->heading;
  in.speed = s->speed;
  in.turn_rate = s->turn_rate;
  in.walk_weight = SmoothStep(s->ramp);
  AdvanceMotion(m, o, control, in.dt, s);
  return in;
}

}  // namespace

SteerMotion MotionOf(const CharacterState& s) {
  return {s.ground, s.heading, s.turn_rate, s.speed, s.ramp, s.time, s.arc};
}

void AdvanceMotion(const LocomotionModel& m, const StreamOptions& o, const SteerControl& control,
                   double dt, SteerMotion* s) {
  if (!(dt > 0.0)) dt = m.StepSeconds(s->speed);
  // The walker moves on: the ground at the gait speed times the walk weight (a start and a stop
  // are the baked walk's ramps), the heading by the yaw rate.
  const double ww = SmoothStep(s->ramp);
  const double v = s->speed * ww;
  s->ground += dt * v * Eigen::Vector2d(std::sin(s->heading), std::cos(s->heading));
  s->arc += dt * v;
  s->heading += dt * s->turn_rate;
  s->time += dt;
  const double asked = std::isfinite(control.speed) ? control.speed : 0.0;
  const bool walk = asked >= 0.5 * m.min_speed;
  const double tb = std::max(o.blend_seconds, 1e-3);
  s->ramp = std::clamp(s->ramp + (walk ? dt : -dt) / tb, 0.0, 1.0);
  const double target = std::clamp(asked, m.min_speed, m.max_speed);
  const double dv = std::clamp(target - s->speed, -o.acceleration * dt, o.acceleration * dt);
  if (walk) s->speed += dv;
  // The yaw rate: toward the heading error over the turn time, bounded, itself lagged; standing,
  // a walker does not turn (it turns as it starts).
  const double error =
      std::isfinite(control.heading) ? WrapAngle(control.heading - s->heading) : 0.0;
  const double want =
      ww * std::clamp(error / std::max(o.turn_time, 1e-3), -o.max_turn_rate, o.max_turn_rate);
  s->turn_rate += (want - s->turn_rate) * std::min(1.0, dt / std::max(o.turn_smoothing, 1e-3));
}

void Step(const LocomotionModel& m, CharacterState* s, const SteerControl& control,
          Walk* recording) {
  SteerMotion motion = MotionOf(*s);
  const StepInput in = SteerInput(m, s->options, &motion, control);
  SetMotion(motion, s);
  StepWith(m, s, in, recording);
  recording->speed = s->speed;
  recording->min_speed = std::min(recording->min_speed, s->speed);
  recording->max_speed = std::max(recording->max_speed, s->speed);
  recording->step_seconds = in.dt;
  recording->stride_hz = m.model->cadence.StrideFrequency(s->speed);
}

void Step(const LocomotionModel& m, std::vector<CharacterState>* states,
          const std::vector<SteerControl>& controls, std::vector<Walk>* recordings) {
  const size_t n = std::min({states->size(), controls.size(), recordings->size()});
  for (size_t i = 0; i < n; ++i) Step(m, &(*states)[i], controls[i], &(*recordings)[i]);
}

void PredictTrack(const LocomotionModel& m, const CharacterState& state,
                  const SteerControl& control, double seconds, double spacing,
                  std::vector<Eigen::Vector2d>* track) {
  track->clear();
  SteerMotion motion = MotionOf(state);  // the controller alone: no cascade is run
  double next = 0.0;
  for (double t = 0.0; t <= seconds && track->size() < 10000;) {
    if (t >= next) {
      track->push_back(motion.ground);
      next += std::max(spacing, 1e-3);
    }
    t += SteerInput(m, state.options, &motion, control).dt;
  }
}

}  // namespace stride
