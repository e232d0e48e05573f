#include "stride/engine/wander.h"

#include <algorithm>
#include <cmath>
#include <limits>

#include "stride/engine/exp_map.h"

namespace stride {

namespace {

constexpr double kPi = 3.14159265358979323846;
// Headings tried about the way to the goal, radians (and the walker's own heading).
constexpr double kOffsets[] = {0.0, 0.35, -0.35, 0.7,  -0.7, 1.05, -1.05,
                               1.4, -1.4, 1.9,   -1.9, 2.5,  -2.5, kPi};
// How much a plan minds being near someone beyond the clearance (metres of comfort).
constexpr double kComfort = 0.6;
constexpr double kComfortWeight = 8.0;  // against turning a radian off the way to the goal

double HeadingTo(const Eigen::Vector2d& from, const Eigen::Vector2d& to) {
  const Eigen::Vector2d d = to - from;
  return std::atan2(d.x(), d.y());
}

}  // namespace

double WanderCrowd::Uniform() {
  // SplitMix64: small, fast, and the same sequence everywhere.
  rng_ += 0x9e3779b97f4a7c15ULL;
  unsigned long long z = rng_;
  z = (z ^ (z >> 30)) * 0xbf58476d1ce4e5b9ULL;
  z = (z ^ (z >> 27)) * 0x94d049bb133111ebULL;
  z ^= z >> 31;
  return static_cast<double>(z >> 11) * (1.0 / 9007199254740992.0);
}

void WanderCrowd::NewGoal(Walker* w) {
  const double r = options_.radius * std::sqrt(Uniform()), a = 2.0 * kPi * Uniform();
  w->goal = options_.center + r * Eigen::Vector2d(std::sin(a), std::cos(a));
  w->goal_deadline = w->state.time + 30.0;
}

bool WanderCrowd::Init(const LocomotionModel& model, int count, const WanderOptions& o,
                       std::string* error) {
  std::string dummy;
  if (error == nullptr) error = &dummy;
  walkers_.clear();
  clock_ = 0.0;
  closest_ = closest_obstacle_ = std::numeric_limits<double>::infinity();
  plans_ = blocked_ = 0;
  if (model.model == nullptr) {
    *error = "the locomotion model is not built";
    return false;
  }
  if (count < 1 || count > 10000) {
    *error = "a wandering crowd has 1 to 10000 walkers (asked " + std::to_string(count) + ")";
    return false;
  }
  if (!o.center.allFinite() || !(o.radius > 0.0 && o.radius < 1e4) || !std::isfinite(o.speed) ||
      !(o.clearance >= 0.0 && o.clearance < 10.0) || !(o.horizon > 0.0 && o.horizon <= 30.0) ||
      !(o.replan > 0.0 && o.replan <= 10.0) || !(o.plan_step >= 0.01 && o.plan_step <= o.horizon)) {
    *error =
        "wander options: the region's centre and radius (0 to 10 km), speed, clearance (0 to "
        "10 m), horizon (0 to 30 s), replan (0 to 10 s) and plan step (10 ms to the horizon) must "
        "be finite numbers in their ranges";
    return false;
  }
  model_ = &model;
  options_ = o;
  rng_ = 0x5851f42d4c957f2dULL ^ o.seed;
  inverse_bind_ = BuildMannequin(model.model->skeleton, 0.2).inverse_bind;
  // Start places: apart by twice the clearance (at least 1.2 m), tried at random in the disk.
  const double apart = std::max(1.2, 2.0 * o.clearance);
  std::vector<Eigen::Vector2d> places;
  for (int i = 0; i < count; ++i) {
    bool placed = false;
    for (int attempt = 0; attempt < 400 && !placed; ++attempt) {
      const double r = o.radius * std::sqrt(Uniform()), a = 2.0 * kPi * Uniform();
      const Eigen::Vector2d p = o.center + r * Eigen::Vector2d(std::sin(a), std::cos(a));
      placed = std::all_of(places.begin(), places.end(),
                           [&](const Eigen::Vector2d& q) { return (p - q).norm() >= apart; });
      // Nor on an obstacle's way.
      for (const auto& track : obstacles_)
        for (const TrackPoint& q : track) placed = placed && (p - q.ground).norm() >= apart;
      if (placed) places.push_back(p);
    }
    if (!placed) {
      *error = "the region (radius " + std::to_string(o.radius) + " m) has no room for " +
               std::to_string(count) + " walkers " + std::to_string(apart) +
               " m apart: make it larger";
      return false;
    }
  }
  walkers_.resize(count);
  for (int i = 0; i < count; ++i) {
    Walker& w = walkers_[i];
    w.preferred = std::clamp(o.speed * (0.9 + 0.2 * Uniform()), model.min_speed, model.max_speed);
    w.state.time = 0.0;
    NewGoal(&w);
    const double heading = HeadingTo(places[i], w.goal);
    if (!StartCharacter(model, places[i], heading, w.preferred, false, o.stream, 0.0, &w.state,
                        &w.recording, error))
      return false;
    w.control = {heading, w.preferred};
    w.heading = heading;
    w.next_plan = Uniform() * o.replan;  // plans spread over the replan interval
    w.plan_time = 0.0;
  }
  // Before anyone has planned, each is seen walking on as it starts; then each plans in turn.
  for (Walker& w : walkers_) {
    SteerMotion mo = MotionOf(w.state);
    const int steps = static_cast<int>(std::ceil(o.horizon / o.plan_step - 1e-9));
    w.track.assign(1, mo.ground);
    for (int k = 0; k < steps; ++k) {
      AdvanceMotion(model, w.state.options, w.control, o.plan_step, &mo);
      w.track.push_back(mo.ground);
    }
  }
  for (int i = 0; i < count; ++i) Plan(i);
  Advance(0.0);
  return true;
}

void WanderCrowd::SetObstacles(const std::vector<std::vector<TrackPoint>>& tracks) {
  obstacles_ = tracks;
}

Eigen::Vector2d WanderCrowd::TrackAt(const Walker& w, double t) const {
  if (w.track.empty()) return w.state.ground;
  const double f = (t - w.plan_time) / options_.plan_step;
  if (!(f > 0.0)) return w.track.front();
  const size_t i = static_cast<size_t>(f);
  if (i + 1 >= w.track.size()) return w.track.back();
  const double a = f - static_cast<double>(i);
  return (1.0 - a) * w.track[i] + a * w.track[i + 1];
}

Eigen::Vector2d WanderCrowd::ObstacleAt(const std::vector<TrackPoint>& track, double t) {
  if (track.empty()) return Eigen::Vector2d::Zero();
  if (!(t > track.front().time)) return track.front().ground;
  const auto it = std::upper_bound(track.begin(), track.end(), t,
                                   [](double s, const TrackPoint& p) { return s < p.time; });
  if (it == track.end()) return track.back().ground;
  const TrackPoint& b = *it;
  const TrackPoint& a = *(it - 1);
  const double span = b.time - a.time;
  const double f = span > 0.0 ? (t - a.time) / span : 1.0;
  return (1.0 - f) * a.ground + f * b.ground;
}

bool WanderCrowd::Plan(int i) {
  Walker& w = walkers_[i];
  const LocomotionModel& m = *model_;
  const SteerMotion start = MotionOf(w.state);
  const double t0 = start.time;
  if ((w.goal - start.ground).norm() < 1.0 || t0 > w.goal_deadline) NewGoal(&w);
  const double to_goal = HeadingTo(start.ground, w.goal);
  const double h = options_.plan_step;
  const int steps = std::max(1, static_cast<int>(std::ceil(options_.horizon / h - 1e-9)));
  // Who can come within the clearance over the horizon (others walk at most max_speed).
  const double reach = (start.speed + m.max_speed) * options_.horizon + options_.clearance;
  // Each one near enough to matter, its positions at the plan's steps, and its clearance: a pair
  // already closer than the clearance (pushed together, or at a start) must not come closer.
  others_.clear();
  other_clearance_.clear();
  const double travel = std::max(start.speed, w.preferred) + 1e-3;  // the most this walker goes
  auto add = [&](const auto& position_at) {
    const size_t base = others_.size();
    bool matters = false;
    for (int k = 1; k <= steps; ++k) {
      const Eigen::Vector2d p = position_at(t0 + k * h);
      others_.push_back(p);
      matters =
          matters || (p - start.ground).norm() - travel * k * h < options_.clearance + kComfort;
    }
    if (!matters) {
      others_.resize(base);
      return;
    }
    const Eigen::Vector2d now = position_at(t0);
    other_clearance_.push_back(std::min(options_.clearance, (now - start.ground).norm() - 0.02));
  };
  for (int j = 0; j < count(); ++j) {
    if (j == i || (TrackAt(walkers_[j], t0) - start.ground).norm() >= reach) continue;
    add([&](double t) { return TrackAt(walkers_[j], t); });
  }
  for (const auto& track : obstacles_) add([&](double t) { return ObstacleAt(track, t); });
  const size_t others = other_clearance_.size();
  double best_cost = std::numeric_limits<double>::infinity();
  bool best_blocked = true;
  SteerControl best = w.control;
  auto consider = [&](const SteerControl& c, double bias) {
    SteerMotion mo = start;
    rollout_.resize(steps + 1);
    rollout_[0] = mo.ground;
    // The first conflict (closer than a clearance), how deep the conflicts go over the horizon
    // (the deepest, metres inside a clearance),
    // how near others come beyond their clearance, and how far outside the region.
    double conflict = -1.0, depth = 0.0, near_cost = 0.0, outside = 0.0;
    for (int k = 1; k <= steps; ++k) {
      AdvanceMotion(m, w.state.options, c, h, &mo);
      rollout_[k] = mo.ground;  // the whole track (the others plan against it)
      for (size_t n = 0; n < others; ++n) {
        const double clear = other_clearance_[n];
        const double d = (mo.ground - others_[n * steps + (k - 1)]).norm();
        if (d < clear) {
          if (conflict < 0.0) conflict = k * h;
          depth = std::max(depth, clear - d);
        }
        const double e = std::max(0.0, clear + kComfort - d);
        near_cost += e * e;
      }
      outside += std::max(0.0, (mo.ground - options_.center).norm() - options_.radius);
    }
    const bool blocked = conflict >= 0.0;
    double cost;
    if (blocked) {  // the least bad: conflicts late and shallow
      cost = 1e3 + 1e2 * (options_.horizon - conflict) + 1e4 * depth + bias;
    } else {
      const double turn = std::abs(WrapAngle(c.heading - to_goal));
      const double slow = std::max(0.0, w.preferred - c.speed) / w.preferred;
      cost = turn + 2.0 * slow + kComfortWeight * h * near_cost + h * outside + bias;
    }
    if (cost < best_cost) {
      best_cost = cost;
      best = c;
      best_blocked = blocked;
      best_.assign(rollout_.begin(), rollout_.end());
    }
  };
  for (double v : {w.preferred, m.min_speed}) {
    for (double off : kOffsets) consider({to_goal + off, v}, 0.0);
    consider({start.heading, v}, 0.0);
  }
  consider({start.heading, 0.0}, 0.5);  // a stop, when walking on is no better
  w.control = best;
  w.plan_time = t0;
  w.track = best_;
  ++plans_;
  if (best_blocked) ++blocked_;
  w.blocked = best_blocked;
  return best_blocked;
}

void WanderCrowd::Advance(double seconds) {
  if (model_ == nullptr) return;
  if (std::isfinite(seconds) && seconds > 0.0) clock_ += std::min(seconds, 10.0);
  for (int i = 0; i < count(); ++i) {
    Walker& w = walkers_[i];
    for (int guard = 0;
         guard < 4000 && (w.recording.keys.size() < 2 || w.recording.duration < clock_); ++guard) {
      if (w.state.time >= w.next_plan) {
        // A walker with no clear way looks again soon.
        const bool blocked = Plan(i);
        w.next_plan = w.state.time + (blocked ? options_.plan_step : options_.replan);
      }
      Step(*model_, &w.state, w.control, &w.recording);
    }
    // Keys more than a second old are not drawn again.
    std::vector<WalkKey>& keys = w.recording.keys;
    size_t old = 0;
    while (old + 2 < keys.size() && keys[old + 1].time < clock_ - 1.0) ++old;
    if (old > 64) keys.erase(keys.begin(), keys.begin() + static_cast<long>(old));
    w.recording.Sample(clock_, &w.pose);
    ForwardKinematics(w.recording.skeleton, w.pose, &w.world);
    Eigen::Vector3d ground;
    w.recording.SampleGround(clock_, &ground, &w.heading);
    for (int j = 0; j < kNumJoints; ++j) {
      Eigen::Matrix4f& s = w.skin[j];
      s.setIdentity();
      s.topLeftCorner<3, 3>() = w.world.rotation[j].toRotationMatrix().cast<float>();
      s.topRightCorner<3, 1>() = w.world.position[j].cast<float>() +
                                 s.topLeftCorner<3, 3>() * inverse_bind_[j].topRightCorner<3, 1>();
    }
  }
  // The closest two hips now, and the closest to an obstacle.
  for (int i = 0; i < count(); ++i) {
    const Eigen::Vector3d& a = walkers_[i].pose.root;
    for (int j = i + 1; j < count(); ++j) {
      const Eigen::Vector3d& b = walkers_[j].pose.root;
      closest_ = std::min(closest_, std::hypot(a.x() - b.x(), a.z() - b.z()));
    }
    for (const auto& track : obstacles_) {
      const Eigen::Vector2d g = ObstacleAt(track, clock_);
      closest_obstacle_ = std::min(closest_obstacle_, std::hypot(a.x() - g.x(), a.z() - g.y()));
    }
  }
}

}  // namespace stride
