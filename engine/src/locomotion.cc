#include "stride/engine/locomotion.h"

#include <algorithm>
#include <cassert>
#include <cmath>

#include "stride/engine/exp_map.h"
#include "stride/engine/smooth_step.h"

namespace stride {

namespace {

constexpr double kTwoPi = 6.283185307179586;
constexpr int kToes[2] = {kLeftToeJoint, kRightToeJoint};
constexpr int kOsc = 6;  // the oscillator's index in the cascade
// An output this far from the mean (radians, or metres for the oscillator) is a blow-up.
constexpr double kBlownUp = 100.0;

// One step of subsystem `s` for every walker of `c`, their absolute inputs already in the lower
// rows of xu[s]: on the deviations from the means, [x'; y] = [A B; C D] [x; u] for all walkers
// in one product, the outputs made absolute. A walker whose state leaves the finite numbers, or
// whose output strays absurdly far from the mean (an unstable model, a NaN input), is reset to
// the reference state and given the mean output, and counted.
void RunBlock(const LocomotionModel& m, int s, CascadeState* c) {
  const Subsystem& sub = *m.cascade.subsystems[s];
  const int order = sub.order(), inputs = sub.model.inputs();
  Eigen::MatrixXd& x = c->x[s];
  Eigen::MatrixXd& y = c->y[s];
  Eigen::MatrixXd& xu = c->xu[s];
  Eigen::MatrixXd& xy = c->xy[s];
  xu.topRows(order) = x;
  if (inputs > 0) xu.bottomRows(inputs).colwise() -= sub.input_mean;
  xy.noalias() = m.stacked[s] * xu;
  x = xy.topRows(order);
  y = xy.bottomRows(y.rows());
  // (A NaN fails every comparison: |y| <= kBlownUp holds only for finite outputs in bounds.)
  const int n = c->size();
  const bool all_well = x.allFinite() && (y.array().abs() <= kBlownUp).all();  // the usual case
  for (int i = 0; !all_well && i < n; ++i) {
    if (!x.col(i).allFinite() || !(y.col(i).array().abs() <= kBlownUp).all()) {
      x.col(i) = c->x_reference[s];
      y.col(i).setZero();
      ++c->reset_count(s, i);
    }
  }
  y.colwise() += sub.output_mean;
}

// Walker i's input rows of subsystem s's [x; u].
Eigen::Ref<Eigen::VectorXd> InputOf(const LocomotionModel& m, int s, int i, CascadeState* c) {
  const int order = m.cascade.subsystems[s]->order();
  return c->xu[s].col(i).tail(c->xu[s].rows() - order);
}

// The oscillator one step on for every walker (it runs a step ahead: the sway of the next step,
// for the central difference).
void AdvanceOscillators(const LocomotionModel& m, CascadeState* c) {
  c->sway_prev.swap(c->sway_cur);
  c->sway_cur.swap(c->sway_next);
  c->x_cur.swap(c->x_next);
  c->x_next = c->x[kOsc];
  RunBlock(m, kOsc, c);
  c->sway_next = c->y[kOsc].topRows<3>();
}

// Sizes `c` for n walkers of the model (allocating only when it grows); contents unset.
void SizeCascade(const LocomotionModel& m, int n, CascadeState* c) {
  for (int s = 0; s < 7; ++s) {
    const Subsystem& sub = *m.cascade.subsystems[s];
    const int order = sub.order(), outputs = sub.model.outputs(), inputs = sub.model.inputs();
    c->x[s].resize(order, n);
    c->y[s].resize(outputs, n);
    c->xu[s].resize(order + inputs, n);
    c->xy[s].resize(order + outputs, n);
    Eigen::VectorXd& ref = c->x_reference[s];
    ref.setZero(order);
    if (s == kOsc && sub.reference_state.size() == order) {
      ref = sub.reference_state;
    } else if (sub.state_mean.size() == order) {
      ref = sub.state_mean;
    }
  }
  const int order = m.cascade.subsystems[kOsc]->order();
  c->x_cur.resize(order, n);
  c->x_next.resize(order, n);
  c->sway_prev.resize(3, n);
  c->sway_cur.resize(3, n);
  c->sway_next.resize(3, n);
  c->steps.resize(n);
  c->reset_count.resize(7, n);
  if (static_cast<int>(c->features.size()) < n) c->features.resize(n);
}

}  // namespace

double LocomotionModel::StepSeconds(double speed) const {
  double hz = model->cadence.StrideFrequency(std::clamp(speed, min_speed, max_speed));
  if (!(hz > 0.2 && hz < 5.0)) hz = 0.9;
  return samples_per_stride > 0 ? 1.0 / (hz * samples_per_stride) : 1.0 / model->options.rate_hz;
}

int CascadeState::resets() const { return reset_count.size() > 0 ? reset_count.sum() : 0; }
int CascadeState::resets(int s) const {
  return reset_count.cols() > 0 ? reset_count.row(s).sum() : 0;
}

void CopyCascadeColumn(const CascadeState& a, int from, CascadeState* b, int to) {
  for (int s = 0; s < 7; ++s) {
    b->x[s].col(to) = a.x[s].col(from);
    b->y[s].col(to) = a.y[s].col(from);
  }
  b->reset_count.col(to) = a.reset_count.col(from);
  b->x_cur.col(to) = a.x_cur.col(from);
  b->x_next.col(to) = a.x_next.col(from);
  b->sway_prev.col(to) = a.sway_prev.col(from);
  b->sway_cur.col(to) = a.sway_cur.col(from);
  b->sway_next.col(to) = a.sway_next.col(from);
  b->steps(to) = a.steps(from);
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
  for (int s = 0; s < 7; ++s) {
    const StateSpaceModel& ss = m.cascade.subsystems[s]->model;
    Eigen::MatrixXd& k = m.stacked[s];
    k.resize(ss.order() + ss.outputs(), ss.order() + ss.inputs());
    k << ss.A, ss.B, ss.C, ss.D;
  }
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
  InitCascades(m, 1, &start_step, &first, c);
}

void InitCascades(const LocomotionModel& m, int n, const long* start_steps, const StepInput* firsts,
                  CascadeState* c) {
  const auto& subs = m.cascade.subsystems;
  SizeCascade(m, n, c);
  for (int s = 0; s < 7; ++s) {
    c->x[s].colwise() = c->x_reference[s];
    c->y[s].colwise() = subs[s]->output_mean;
  }
  c->reset_count.setZero();
  // The driven models run for the pre-roll before the first key, so that their states have left
  // the prior mean and follow the gait; the oscillator starts as many steps earlier, and further
  // on by start_step (a continued walk keeps its gait phase).
  const long period = m.samples_per_stride > 0 ? m.samples_per_stride : 1000000;
  for (int i = 0; i < n; ++i) {
    const long start = start_steps[i] > 0 ? start_steps[i] % period : 0;
    const long advance = ((start - m.preroll) % period + period) % period;
    Eigen::VectorXd x = c->x[kOsc].col(i);
    for (long k = 0; k < advance; ++k) x = subs[kOsc]->model.A * x;
    c->x[kOsc].col(i) = x;
  }
  // The oscillator runs one step ahead for a central difference of the sway; the gait phase
  // comes from its own state (the quantity the models were identified with, read off the pelvis).
  // Two advances from rest give the sway now and next; the one before is extrapolated.
  c->x_next = c->x[kOsc];
  c->sway_next.setZero();
  c->sway_cur.setZero();
  AdvanceOscillators(m, c);
  AdvanceOscillators(m, c);
  c->sway_prev = c->sway_cur - (c->sway_next - c->sway_cur);
  c->steps.setZero();
  std::vector<WalkKey> scratch(n);
  std::vector<WalkKey*> keys(n);
  for (int i = 0; i < n; ++i) keys[i] = &scratch[i];
  for (int k = 0; k < m.preroll; ++k) StepCascades(m, firsts, c, keys.data());
}

void StepCascade(const LocomotionModel& m, const StepInput& in, CascadeState* c, WalkKey* key) {
  assert(c->size() == 1 && "StepCascade steps a state of one walker");
  WalkKey* keys[1] = {key};
  StepCascades(m, &in, c, keys);
}

void StepCascades(const LocomotionModel& m, const StepInput* in, CascadeState* c,
                  WalkKey* const* keys) {
  const int n = c->size();
  if (n <= 0) return;
  const auto& subs = m.cascade.subsystems;
  const ModelOptions& mo = m.model->options;
  const Eigen::Vector3d no_neck = Eigen::Vector3d::Zero();
  // SP: the inputs of steady walking at the gait speed (the models never see a standing start),
  // the pelvis velocity from the oscillator's sway, the gait phase off its own state.
  for (int i = 0; i < n; ++i) {
    PelvisFeatures& f = c->features[i];
    const double dt = in[i].dt > 0.0 ? in[i].dt : m.StepSeconds(in[i].speed);
    f.velocity = Eigen::Vector3d(0.0, 0.0, in[i].speed) +
                 (c->sway_next.col(i) - c->sway_prev.col(i)) / (2.0 * dt);
    f.height = m.pelvis_height + c->sway_cur(1, i);
    if (!OscillatorPhase(*subs[kOsc], c->x_cur.col(i), &f.phase))
      f.phase = kTwoPi * c->steps(i) / std::max(m.samples_per_stride, 1);
    f.speed = in[i].speed;
    f.turn_rate = LimitedTurnRate(mo, in[i].turn_rate);
    [[maybe_unused]] const bool ok =
        SubsystemInput(mo, SubsystemKind::kSp, f, no_neck, InputOf(m, 0, i, c));
    assert(ok && "SP's input size is not the layout of its model options");
  }
  RunBlock(m, 0, c);
  // Legs and spine: SP's pelvis rotation with the same path inputs (one layout for the three).
  for (int i = 0; i < n; ++i) {
    PelvisFeatures& f = c->features[i];
    f.rotation = c->y[0].col(i).head<3>();
    [[maybe_unused]] const bool ok =
        SubsystemInput(mo, SubsystemKind::kPelvisDriven, f, no_neck, InputOf(m, 1, i, c));
    assert(ok && "a pelvis-driven input size is not the layout of the model options");
  }
  for (int s = 2; s <= 3; ++s)
    c->xu[s].bottomRows(c->xu[1].rows() - subs[1]->order()) =
        c->xu[1].bottomRows(c->xu[1].rows() - subs[1]->order());
  for (int s = 1; s <= 3; ++s) RunBlock(m, s, c);
  // Arms: the spine's Neck.
  for (int i = 0; i < n; ++i) {
    const Eigen::Vector3d neck = c->y[3].col(i).segment<3>(m.cascade.neck_row);
    [[maybe_unused]] const bool ok =
        SubsystemInput(mo, SubsystemKind::kNeckDriven, c->features[i], neck, InputOf(m, 4, i, c));
    assert(ok && "an arm's input size is not the layout of the model options");
  }
  c->xu[5].bottomRows(c->xu[4].rows() - subs[4]->order()) =
      c->xu[4].bottomRows(c->xu[4].rows() - subs[4]->order());
  for (int s = 4; s <= 5; ++s) RunBlock(m, s, c);
  // Each walker's pose: the chains' joint rotations, the pelvis in the world, blended with
  // standing by the walk weight.
  for (int i = 0; keys != nullptr && i < n; ++i) {
    WalkKey* key = keys[i];
    key->time = in[i].time;
    key->arc = in[i].arc;
    key->walk_weight = std::clamp(in[i].walk_weight, 0.0, 1.0);
    key->ground = Eigen::Vector3d(in[i].ground.x(), 0.0, in[i].ground.y());
    key->heading = in[i].heading;
    key->contact = {false, false};
    key->lock_weight = {0.0, 0.0};
    const Eigen::Quaterniond heading = QuatFromYaw(in[i].heading);
    const double ww = key->walk_weight;
    std::array<Eigen::Quaterniond, kNumJoints> walking;
    for (auto& q : walking) q.setIdentity();
    walking[0] = heading * QuatFromExpMap(c->features[i].rotation);
    for (int s = 1; s <= 5; ++s) {
      const std::vector<int>& joints = subs[s]->joints;
      for (size_t j = 0; j < joints.size(); ++j)
        walking[joints[j]] = QuatFromExpMap(c->y[s].block<3, 1>(3 * j, i));
    }
    for (int j = 0; j < kNumJoints; ++j) {
      const Eigen::Quaterniond stand = j == 0 ? heading * m.standing.local[0] : m.standing.local[j];
      if (ww >= 1.0) {
        // Walking: the slerp's end, which is the walking rotation on the standing one's side
        // (slerp(1, q) is exactly that; its acos and sines are saved).
        key->pose.local[j] =
            stand.dot(walking[j]) < 0.0 ? Eigen::Quaterniond(-walking[j].coeffs()) : walking[j];
        key->pose.local[j].normalize();
      } else {
        key->pose.local[j] = stand.slerp(ww, walking[j]).normalized();
      }
    }
    key->pose.root = Eigen::Vector3d(in[i].ground.x(), m.pelvis_height, in[i].ground.y()) +
                     ww * (heading * c->sway_cur.col(i));
  }
  AdvanceOscillators(m, c);
  c->steps += 1;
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
  w.ankle_floor = m.ankle_floor;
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
    std::vector<FootLock>& locks = s->plan_locks;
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
    const double dt = s->keys[i].dt > 0 ? s->keys[i].dt : m.StepSeconds(s->speed);
    for (int foot = 0; foot < 2; ++foot) {
      std::vector<LegSample>& legs = s->plan_legs[foot];
      legs.resize(grounded_end - from);
      for (size_t k = from; k < grounded_end; ++k) legs[k - from] = s->keys[k].legs[foot];
      ToeContacts(legs, dt, s->speed, m.toe_floor, 1.0, &s->plan_contacts[foot]);
    }
    for (int foot = 0; foot < 2; ++foot) {
      PlanFootLocks(s->plan_legs[foot], m.leg_length[foot], dt, s->speed, m.toe_floor, 1.0, &locks,
                    std::min(kFootRampIn, seen), starts, ends, &s->plan_contacts[1 - foot],
                    &s->plan_contacts[foot]);
      const FootLock& lock = locks[i - from];
      p.key.contact[foot] = lock.contact;
      p.key.lock_weight[foot] = lock.weight;
      p.key.lock_target[foot] = lock.Placed();
      // The plant decided when the foot came down holds while it holds: the planner, seeing more
      // of the contact now, would move it (a foot sliding under a held toe). Before that the foot
      // is in the air, steered onto the plant as the planner sees it. Letting go, the toe keeps
      // the plant's place at its own height (the lock's).
      bool same = false;
      if (i > 0 && s->keys[i - 1].held[foot] && lock.weight > 0.0 && !lock.steer) {
        const Eigen::Vector3d& held = s->keys[i - 1].key.lock_target[foot];
        same = std::hypot(held.x() - lock.target.x(), held.z() - lock.target.z()) < 0.10;
        if (same) {
          p.key.lock_target[foot].x() = held.x();
          p.key.lock_target[foot].z() = held.z();
        }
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

namespace {

// After the cascade made walker s's newest key from `in`: the key's clearance over the floor for
// the grounding, then the keys that became final.
void EndStep(const LocomotionModel& m, CharacterState* s, const StepInput& in, Walk* recording) {
  CharacterState::Pending& p = s->keys.back();
  p.dt = in.dt > 0.0 ? in.dt : m.StepSeconds(in.speed);
  p.speed = in.speed;
  p.clearance = GroundClearance(m, p.key.pose, &s->scratch);
  ++s->made;
  recording->model_resets = s->cascade.resets();
  Advance(m, s, false, recording);
}

}  // namespace

void StepWith(const LocomotionModel& m, CharacterState* s, const StepInput& in, Walk* recording) {
  s->keys.emplace_back();
  StepCascade(m, in, &s->cascade, &s->keys.back().key);
  EndStep(m, s, in, recording);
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

namespace {

// What a steered walker's recording says of its speed and step, after a step with `in`.
void RecordSteering(const LocomotionModel& m, const CharacterState& s, const StepInput& in,
                    Walk* recording) {
  recording->speed = s.speed;
  recording->min_speed = std::min(recording->min_speed, s.speed);
  recording->max_speed = std::max(recording->max_speed, s.speed);
  recording->step_seconds = in.dt;
  recording->stride_hz = m.model->cadence.StrideFrequency(s.speed);
}

}  // namespace

void Step(const LocomotionModel& m, CharacterState* s, const SteerControl& control,
          Walk* recording) {
  SteerMotion motion = MotionOf(*s);
  const StepInput in = SteerInput(m, s->options, &motion, control);
  SetMotion(motion, s);
  StepWith(m, s, in, recording);
  RecordSteering(m, *s, in, recording);
}

void Step(const LocomotionModel& m, int n, CharacterState* const* states,
          const SteerControl* controls, Walk* const* recordings, StepBatch* batch) {
  if (n <= 0) return;
  // Each walker's steering input and a new key; its cascade gathered into the batch's column;
  // the cascade for all of them at once and given back; then each walker's grounding and planner.
  std::vector<StepInput>& in = batch->inputs;
  std::vector<WalkKey*>& keys = batch->keys;
  in.resize(n);
  keys.resize(n);
  SizeCascade(m, n, &batch->cascade);
  for (int i = 0; i < n; ++i) {
    CharacterState* s = states[i];
    SteerMotion motion = MotionOf(*s);
    in[i] = SteerInput(m, s->options, &motion, controls[i]);
    SetMotion(motion, s);
    s->keys.emplace_back();
    keys[i] = &s->keys.back().key;
    CopyCascadeColumn(s->cascade, 0, &batch->cascade, i);
  }
  StepCascades(m, in.data(), &batch->cascade, keys.data());
  for (int i = 0; i < n; ++i) {
    CopyCascadeColumn(batch->cascade, i, &states[i]->cascade, 0);
    EndStep(m, states[i], in[i], recordings[i]);
    RecordSteering(m, *states[i], in[i], recordings[i]);
  }
}

void Step(const LocomotionModel& m, std::vector<CharacterState>* states,
          const std::vector<SteerControl>& controls, std::vector<Walk>* recordings,
          StepBatch* batch) {
  const int n = static_cast<int>(std::min({states->size(), controls.size(), recordings->size()}));
  std::vector<CharacterState*>& s = batch->characters;
  std::vector<Walk*>& r = batch->recordings;
  s.resize(n);
  r.resize(n);
  for (int i = 0; i < n; ++i) {
    s[i] = &(*states)[i];
    r[i] = &(*recordings)[i];
  }
  Step(m, n, s.data(), controls.data(), r.data(), batch);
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
