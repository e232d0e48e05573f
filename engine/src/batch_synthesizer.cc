#include "stride/engine/batch_synthesizer.h"

#include <algorithm>
#include <cmath>
#include <limits>

#include "stride/engine/exp_map.h"
#include "stride/engine/synthesizer.h"

namespace stride {

namespace {

// Exp map to quaternion in single precision (series near zero), for the GPU's matrices.
Eigen::Quaternionf QuatFromExpMapF(float x, float y, float z) {
  const float t2 = x * x + y * y + z * z;
  float s, c;
  if (t2 < 1e-8f) {
    s = 0.5f - t2 / 48.0f;
    c = 1.0f - t2 / 8.0f;
  } else {
    const float t = std::sqrt(t2);
    s = std::sin(0.5f * t) / t;
    c = std::cos(0.5f * t);
  }
  return Eigen::Quaternionf(c, s * x, s * y, s * z);
}

}  // namespace

std::vector<CrowdMember> SpreadCrowd(const std::vector<double>& lengths, int count, double speed,
                                     const CrowdLayout& layout, int samples_per_stride) {
  std::vector<CrowdMember> members(std::max(count, 0));
  const int paths = std::max(1, static_cast<int>(lengths.size()));
  const int lanes = std::clamp(layout.lanes, 1, 1000);
  const double spacing = std::isfinite(layout.lane_spacing) ? layout.lane_spacing : 0.9;
  const double spread = std::isfinite(layout.speed_spread) ? layout.speed_spread : 0.0;
  const int spp = std::max(1, samples_per_stride);
  for (int i = 0; i < count; ++i) {
    CrowdMember& c = members[i];
    c.path = i % paths;
    const int on_path = (count - c.path + paths - 1) / paths;  // characters on this path
    const int k = i / paths;                                   // this one's index among them
    c.lateral = spacing * ((k % lanes) - 0.5 * (lanes - 1));
    const double length = c.path < static_cast<int>(lengths.size()) ? lengths[c.path] : 0.0;
    c.start_arc = length * k / on_path;
    c.speed = speed * (1.0 + spread * 0.5 * ((i * 3) % 5 - 2));
    c.start_step = (i * 7) % spp;
  }
  return members;
}

bool BatchSynthesizer::Init(const WalkModel& model, const std::vector<BezierPath>& paths,
                            const std::vector<CrowdMember>& members, std::string* error) {
  std::string dummy;
  if (error == nullptr) error = &dummy;
  if (members.empty() || members.size() > 1000000) {
    *error = "the number of characters must be between 1 and 1000000";
    return false;
  }
  if (paths.empty()) {
    *error = "a crowd needs a path to walk";
    return false;
  }
  auto own = std::make_shared<WalkModel>(model);
  LocomotionModel loco;
  if (!BuildLocomotion(*own, &loco, error)) return false;
  std::vector<Route> routes(paths.size());
  for (size_t p = 0; p < paths.size(); ++p) {
    if (!routes[p].arc.Build(paths[p], error)) {
      if (paths.size() > 1) *error = "crowd path " + std::to_string(p + 1) + ": " + *error;
      return false;
    }
  }
  std::vector<Walker> walkers(members.size());
  for (size_t i = 0; i < members.size(); ++i) {
    const CrowdMember& c = members[i];
    if (c.path < 0 || c.path >= static_cast<int>(paths.size())) {
      *error = "crowd member " + std::to_string(i + 1) + " walks path " +
               std::to_string(c.path + 1) + ", and there are " + std::to_string(paths.size());
      return false;
    }
    if (!std::isfinite(c.lateral) || !std::isfinite(c.start_arc) || !std::isfinite(c.speed)) {
      *error = "crowd member " + std::to_string(i + 1) +
               ": its lane, start and speed must be finite numbers";
      return false;
    }
    Route& r = routes[c.path];
    const double v = std::clamp(c.speed, loco.min_speed, loco.max_speed);
    // One followed path per speed on a route (its smoothing follows the speed).
    auto it = std::find(r.speeds.begin(), r.speeds.end(), v);
    if (it == r.speeds.end()) {
      r.speeds.push_back(v);
      r.followed.emplace_back();
      r.followed.back().Build(r.arc, FollowSigma(*own, v));
      it = r.speeds.end() - 1;
    }
    Walker& w = walkers[i];
    w.route = c.path;
    w.followed = static_cast<int>(it - r.speeds.begin());
    w.lateral = c.lateral;
    w.speed = v;
    w.input.speed = v;
    w.input.dt = loco.StepSeconds(v);
    w.input.arc = r.arc.length() > 0.0 ? std::fmod(c.start_arc, r.arc.length()) : 0.0;
    if (w.input.arc < 0.0) w.input.arc += r.arc.length();
  }
  model_ = std::move(own);
  loco_ = std::move(loco);
  routes_ = std::move(routes);
  walkers_ = std::move(walkers);
  time_ = 0.0;
  const SkinnedMesh ibm_source = BuildMannequin(model_->skeleton, 0.2);
  inverse_bind_ = ibm_source.inverse_bind;
  for (int j = 0; j < kNumJoints; ++j) offsets_[j] = model_->skeleton.offsets[j].cast<float>();
  local_.assign(walkers_.size() * kNumJoints, Eigen::Quaternionf::Identity());
  root_.assign(walkers_.size(), Eigen::Vector3f::Zero());
  pos_.assign(walkers_.size() * kNumJoints, Eigen::Vector3f::Zero());
  skin_.assign(walkers_.size() * kNumJoints, Eigen::Matrix4f::Identity());
  // The walkers by speed: each speed's walkers step together.
  groups_.clear();
  const int n = count();
  for (int i = 0; i < n; ++i) {
    const double v = walkers_[i].speed;
    auto g =
        std::find_if(groups_.begin(), groups_.end(), [v](const Group& x) { return x.speed == v; });
    if (g == groups_.end()) {
      groups_.emplace_back();
      g = groups_.end() - 1;
      g->speed = v;
      g->dt = walkers_[i].input.dt;
    }
    g->walkers.push_back(i);
  }
  // The cascades as walks that start there start them (the pre-roll on each one's first input,
  // its gait start_step steps along); drawn standing there until their first step.
  for (Group& g : groups_) {
    const size_t size = g.walkers.size();
    std::vector<long> start_steps(size);
    g.inputs.resize(size);
    for (size_t k = 0; k < size; ++k) {
      const int i = g.walkers[k];
      Walker& w = walkers_[i];
      NextInput(&w, false);
      start_steps[k] = members[i].start_step;
      g.inputs[k] = w.input;
      Eigen::Quaternionf* q = &local_[static_cast<size_t>(i) * kNumJoints];
      for (int j = 0; j < kNumJoints; ++j) q[j] = loco_.standing.local[j].cast<float>();
      q[0] = QuatFromYaw(w.input.heading).cast<float>() * q[0];
      root_[i] = Eigen::Vector3d(w.input.ground.x(), loco_.pelvis_height, w.input.ground.y())
                     .cast<float>();
      w.heading = w.input.heading;
      w.lift = std::numeric_limits<float>::quiet_NaN();
      PoseOf(i);
      w.lift = std::numeric_limits<float>::quiet_NaN();  // the first step grounds itself
    }
    InitCascades(loco_, static_cast<int>(size), start_steps.data(), g.inputs.data(), &g.cascade);
  }
  return true;
}

bool BatchSynthesizer::Init(const WalkModel& model, const BezierPath& path, int count, double speed,
                            std::string* error, const CrowdLayout& layout) {
  std::string dummy;
  if (error == nullptr) error = &dummy;
  if (count < 1 || count > 1000000) {
    *error = "the number of characters must be between 1 and 1000000";
    return false;
  }
  ArcLengthPath arc;
  if (!arc.Build(path, error)) return false;
  const std::vector<CrowdMember> members = SpreadCrowd(
      {arc.length()}, count, speed, layout, std::max(1, model.options.samples_per_stride));
  return Init(model, std::vector<BezierPath>{path}, members, error);
}

void BatchSynthesizer::NextInput(Walker* w, bool move) {
  const Route& r = routes_[w->route];
  StepInput& in = w->input;
  if (move) {
    in.arc += w->speed * in.dt;
    if (!r.arc.closed() && in.arc > r.arc.length()) in.arc -= r.arc.length();
    in.time += in.dt;
  }
  const PathSample ps = r.followed[w->followed].Sample(in.arc);
  const Eigen::Vector2d left(std::cos(ps.heading), -std::sin(ps.heading));
  in.ground = ps.position + w->lateral * left;
  in.heading = ps.heading;
  // The gait speed is the walker's own over the ground (as PathFollower::Input): a cut corner's
  // and a lane's on the inside of a curve are slower.
  const FollowedPath& f = r.followed[w->followed];
  const double curvature = f.Curvature(in.arc);
  in.speed = w->speed * std::max(0.0, f.SpeedFactor(in.arc) - w->lateral * curvature);
  in.turn_rate = model_->options.turn_input ? w->speed * curvature : 0.0;
  in.walk_weight = 1.0;
}

void BatchSynthesizer::KeyOf(const Group& g, int k) {
  // The cascade's outputs of walker k of the group as its pose (steady walking: no blend with
  // standing), in single precision.
  const int i = g.walkers[k];
  Walker& w = walkers_[i];
  const CascadeState& c = g.cascade;
  const StepInput& in = g.inputs[k];
  const Eigen::Quaternionf heading(
      Eigen::AngleAxisf(static_cast<float>(in.heading), Eigen::Vector3f::UnitY()));
  Eigen::Quaternionf* q = &local_[static_cast<size_t>(i) * kNumJoints];
  for (int j = 0; j < kNumJoints; ++j) q[j].setIdentity();
  q[0] =
      heading * QuatFromExpMapF(static_cast<float>(c.y[0](0, k)), static_cast<float>(c.y[0](1, k)),
                                static_cast<float>(c.y[0](2, k)));
  for (int s = 1; s <= 5; ++s) {
    const std::vector<int>& joints = loco_.cascade.subsystems[s]->joints;
    for (size_t j = 0; j < joints.size(); ++j) {
      const int r = static_cast<int>(3 * j);
      q[joints[j]] =
          QuatFromExpMapF(static_cast<float>(c.y[s](r, k)), static_cast<float>(c.y[s](r + 1, k)),
                          static_cast<float>(c.y[s](r + 2, k)));
    }
  }
  // The sway of this step (the oscillator has moved on by one).
  root_[i] =
      Eigen::Vector3f(static_cast<float>(in.ground.x()), static_cast<float>(loco_.pelvis_height),
                      static_cast<float>(in.ground.y())) +
      heading * c.sway_prev.col(k).cast<float>();
  w.heading = in.heading;
}

void BatchSynthesizer::PoseOf(int i) {
  Walker& w = walkers_[i];
  const Eigen::Quaternionf* q = &local_[static_cast<size_t>(i) * kNumJoints];
  Eigen::Vector3f* p = &pos_[static_cast<size_t>(i) * kNumJoints];
  Eigen::Matrix4f* m = &skin_[static_cast<size_t>(i) * kNumJoints];
  Eigen::Quaternionf world[kNumJoints];
  p[0] = root_[i];
  world[0] = q[0];
  for (int j = 1; j < kNumJoints; ++j) {
    const int parent = kJointParents[j];
    p[j] = p[parent] + world[parent] * offsets_[j];
    world[j] = world[parent] * q[j];
  }
  // The lowest foot on the floor (its toe on the toe floor or its ankle on the ankle floor), as
  // the stream grounds its keys; eased over a step or two, since a crowd has no look ahead to
  // smooth over.
  float clearance = std::numeric_limits<float>::max();
  for (int toe : {kLeftToeJoint, kRightToeJoint})
    clearance = std::min({clearance, p[toe].y() - static_cast<float>(loco_.toe_floor),
                          p[toe - 1].y() - static_cast<float>(loco_.ankle_floor)});
  w.lift = std::isnan(w.lift) ? clearance : 0.5f * (w.lift + clearance);
  for (int j = 0; j < kNumJoints; ++j) p[j].y() -= w.lift;
  for (int j = 0; j < kNumJoints; ++j) {
    Eigen::Matrix4f& s = m[j];
    s.setIdentity();
    s.topLeftCorner<3, 3>() = world[j].toRotationMatrix();
    // inverse bind is a pure translation: world * ibm = [R | p + R t]
    s.topRightCorner<3, 1>() =
        p[j] + s.topLeftCorner<3, 3>() * inverse_bind_[j].topRightCorner<3, 1>();
  }
}

void BatchSynthesizer::StepGroup(Group* g) {
  const size_t size = g->walkers.size();
  for (size_t k = 0; k < size; ++k) g->inputs[k] = walkers_[g->walkers[k]].input;
  StepCascades(loco_, g->inputs.data(), &g->cascade, nullptr);
  for (size_t k = 0; k < size; ++k) {
    KeyOf(*g, static_cast<int>(k));
    PoseOf(g->walkers[k]);
    NextInput(&walkers_[g->walkers[k]], true);
  }
  g->clock += g->dt;
}

void BatchSynthesizer::Step() {
  for (Group& g : groups_) StepGroup(&g);
}

void BatchSynthesizer::Advance(double seconds, int max_steps) {
  if (!(seconds > 0.0)) return;
  time_ += seconds;
  for (Group& g : groups_) {
    for (int k = 0; k < std::max(max_steps, 1) && g.clock + g.dt <= time_; ++k) StepGroup(&g);
    g.clock = std::max(g.clock, time_ - g.dt);  // a long frame drops what it could not make
  }
}

long BatchSynthesizer::model_resets() const {
  long n = 0;
  for (const Group& g : groups_) n += g.cascade.resets();
  return n;
}

}  // namespace stride
