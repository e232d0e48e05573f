#include "stride/engine/locomotion.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <limits>

#include "stride/engine/exp_map.h"
#include "stride/engine/gait_metrics.h"
#include "test_data.h"

namespace stride {
namespace {

constexpr double kPi = 3.14159265358979323846;

const WalkModel& Model() { return testing::DefaultModel(); }

const LocomotionModel& Loco() {
  static const LocomotionModel loco = [] {
    LocomotionModel m;
    std::string err;
    EXPECT_TRUE(BuildLocomotion(Model(), &m, &err)) << err;
    return m;
  }();
  return loco;
}

double MaxJointDistance(const Skeleton& skeleton, const Pose& a, const Pose& b) {
  WorldPose wa, wb;
  ForwardKinematics(skeleton, a, &wa);
  ForwardKinematics(skeleton, b, &wb);
  double d = 0.0;
  for (int j = 0; j < kNumJoints; ++j) d = std::max(d, (wa.position[j] - wb.position[j]).norm());
  return d;
}

// The baked walk is the stream seeing far enough ahead: fed the path follower's inputs, with a
// look ahead longer than a contact, the stream makes the same keys, grounding and plants.
TEST(Locomotion, TheStreamRemakesTheBakedWalkKeyForKey) {
  if (Model().subsystems.empty()) return;
  for (const char* preset : {"line", "s-curve"}) {
    BezierPath path;
    ASSERT_TRUE(PathPreset(preset, &path));
    SynthOptions o;
    Walk baked;
    std::string err;
    ASSERT_TRUE(SynthesizeWalk(Model(), path, o, &baked, &err)) << err;
    const WalkKey& first = baked.keys.front();
    StreamOptions so;
    so.lookahead = 70;  // more than a contact, and two strides (the steps out of standing)
    so.lookback = 80;
    CharacterState state;
    Walk rec;
    // Started as the baked walk starts (the cascade pre-rolled on the path's first input, its turn
    // rate included), then fed the path follower's inputs as the baked walk had them.
    PathFollower follower;
    ASSERT_TRUE(follower.Build(Loco(), path, o, &err)) << err;
    ASSERT_TRUE(StartOnPath(Loco(), follower, so, 0, &state, &rec, &err)) << err;
    ASSERT_EQ(state.ground.x(), first.ground.x());
    for (int k = 0; k < baked.steps(); ++k) {
      const StepInput in = follower.Input(baked.keys[k].time, baked.step_seconds);
      ASSERT_EQ(in.ground.x(), baked.keys[k].ground.x()) << k;
      StepWith(Loco(), &state, in, &rec);
    }
    Flush(Loco(), &state, &rec);
    ASSERT_EQ(rec.steps(), baked.steps()) << preset;
    double root = 0.0, rot = 0.0, target = 0.0;
    for (int k = 0; k < baked.steps(); ++k) {
      const WalkKey& a = baked.keys[k];
      const WalkKey& b = rec.keys[k];
      root = std::max(root, (a.pose.root - b.pose.root).norm());
      for (int j = 0; j < kNumJoints; ++j)
        rot = std::max(rot, GeodesicAngle(a.pose.local[j], b.pose.local[j]));
      for (int f = 0; f < 2; ++f) {
        if (a.lock_weight[f] > 0)
          target = std::max(target, (a.lock_target[f] - b.lock_target[f]).norm());
        EXPECT_EQ(a.contact[f], b.contact[f]) << preset << " key " << k << " foot " << f;
        EXPECT_EQ(a.lock_weight[f], b.lock_weight[f]) << preset << " key " << k << " foot " << f;
      }
    }
    EXPECT_LT(root, 1e-12) << preset;
    EXPECT_LT(rot, 1e-9) << preset;
    EXPECT_LT(target, 1e-12) << preset;
    // And it samples alike, although its keys carry their own times.
    Pose pa, pb;
    for (double t = 0.0; t < baked.duration; t += 0.37) {
      baked.Sample(t, &pa);
      rec.Sample(t, &pb);
      EXPECT_LT(MaxJointDistance(baked.skeleton, pa, pb), 1e-9) << preset << " at " << t;
    }
  }
}

// The farthest a held toe (lock weight 1) is from its plant at the keys of walk `w` from time
// `from` on: soft IK eases a nearly straight leg short of it (centimetres at a brisk walk).
double HeldToeDrift(const Walk& w, double from) {
  double drift = 0.0;
  Pose p;
  WorldPose world;
  for (const WalkKey& k : w.keys) {
    if (k.time < from) continue;
    for (int f = 0; f < 2; ++f) {
      if (k.lock_weight[f] < 1.0) continue;
      w.Sample(k.time, &p);
      ForwardKinematics(w.skeleton, p, &world);
      Eigen::Vector3d plant = k.lock_target[f];
      plant.y() = std::max(plant.y(), w.toe_floor);
      drift =
          std::max(drift, (world.position[f == 0 ? kLeftToeJoint : kRightToeJoint] - plant).norm());
    }
  }
  return drift;
}

struct Steered {
  CharacterState state;
  Walk rec;
};

// Steps a walker until its recording reaches `until` seconds.
void StepUntil(Steered* s, const SteerControl& c, double until) {
  while (s->rec.keys.empty() || s->rec.duration < until) Step(Loco(), &s->state, c, &s->rec);
}

Steered StartStanding() {
  Steered s;
  std::string err;
  EXPECT_TRUE(StartCharacter(Loco(), Eigen::Vector2d::Zero(), 0.0, 1.3, false, StreamOptions(), 0.0,
                             &s.state, &s.rec, &err))
      << err;
  return s;
}

// The path follower as a controller of the stream: a closed path walked for ever, one model step
// at a time, with no stretches and no restarts. Its keys are the baked walk's (the same follower,
// the same cascade and grounding) and after an hour it still walks the circle with its feet
// planting, its memory bounded.
TEST(Locomotion, AClosedPathIsStreamedForEver) {
  BezierPath circle;
  ASSERT_TRUE(PathPreset("circle", &circle));
  SynthOptions o;
  o.duration = 60.0;
  o.stop_at_end = false;
  Walk baked;
  std::string err;
  ASSERT_TRUE(SynthesizeWalk(Model(), circle, o, &baked, &err)) << err;
  PathFollower follower;
  ASSERT_TRUE(follower.Build(Loco(), circle, o, &err)) << err;
  CharacterState state;
  Walk rec;
  ASSERT_TRUE(StartOnPath(Loco(), follower, StreamOptions(), 0, &state, &rec, &err)) << err;
  while (rec.steps() < baked.steps() - 20) StepPath(Loco(), follower, &state, &rec);
  double worst_root = 0.0, worst_turn = 0.0, worst_time = 0.0;
  for (int k = 0; k < rec.steps(); ++k) {
    worst_time = std::max(worst_time, std::abs(rec.keys[k].time - baked.keys[k].time));
    worst_root = std::max(worst_root, (rec.keys[k].pose.root - baked.keys[k].pose.root).norm());
    for (int j = 0; j < kNumJoints; ++j)
      worst_turn = std::max(worst_turn,
                            GeodesicAngle(rec.keys[k].pose.local[j], baked.keys[k].pose.local[j]));
  }
  EXPECT_LT(worst_time, 1e-9);
  EXPECT_LT(worst_root, 1e-9);
  EXPECT_LT(worst_turn, 1e-9);
  // Then an hour round the circle (radius 3 m about the origin).
  const double hour = 3600.0;
  double nearest = 1e9, farthest = 0.0;
  size_t most_pending = 0;
  int held[2] = {0, 0}, last_minute = 0;
  while (state.time < hour) {
    StepPath(Loco(), follower, &state, &rec);
    most_pending = std::max(most_pending, state.keys.size());
    if (rec.keys.size() > 4000) rec.keys.erase(rec.keys.begin(), rec.keys.end() - 100);
    const WalkKey& key = rec.keys.back();
    const double r = std::hypot(key.pose.root.x(), key.pose.root.z());
    nearest = std::min(nearest, r);
    farthest = std::max(farthest, r);
    if (key.time > hour - 60.0) {
      ++last_minute;
      for (int f = 0; f < 2; ++f) held[f] += key.lock_weight[f] >= 0.99;
    }
  }
  EXPECT_EQ(rec.model_resets, 0);
  EXPECT_GT(nearest, 2.7);
  EXPECT_LT(farthest, 3.3);
  EXPECT_NEAR(rec.distance, follower.speed() * (hour - 0.5 * o.blend_seconds), 0.01 * hour);
  EXPECT_LT(most_pending,
            static_cast<size_t>(StreamOptions().lookback + StreamOptions().lookahead + 16));
  for (int f = 0; f < 2; ++f) EXPECT_GT(held[f], last_minute * 3 / 10) << "foot " << f;
}

TEST(Locomotion, SteeringReachesTheAskedHeadingAndSpeedAndTheFeetKeepPlanting) {
  if (Model().subsystems.empty()) return;
  Steered s = StartStanding();
  SteerControl c;
  c.speed = 1.3;
  c.heading = 0.0;
  StepUntil(&s, c, 6.0);
  EXPECT_NEAR(s.state.speed, 1.3, 1e-6);
  EXPECT_NEAR(s.rec.keys.back().walk_weight, 1.0, 1e-9);
  // Up to speed: the ground moves at 1.3 m/s along +z.
  const WalkKey& k0 = s.rec.keys[s.rec.steps() - 31];
  const WalkKey& k1 = s.rec.keys.back();
  EXPECT_NEAR((k1.ground - k0.ground).norm() / (k1.time - k0.time), 1.3, 0.01);
  // A left turn to +x, then faster.
  c.heading = 0.5 * kPi;
  c.speed = 1.6;
  StepUntil(&s, c, 12.0);
  EXPECT_NEAR(s.state.heading, 0.5 * kPi, 0.02);
  EXPECT_NEAR(s.state.speed, 1.6, 1e-6);
  const Eigen::Vector3d track = s.rec.keys.back().ground - s.rec.keys[s.rec.steps() - 31].ground;
  EXPECT_GT(track.x(), 0.95 * track.norm()) << "walking along +x";
  // The feet keep planting while steered: each foot holds a plant for a good part of the last
  // six seconds, and a held toe stays within the 2 cm of its plant that the leg's solve leaves
  // it near full reach (kRiseFrom in synthesizer.cc; the baked walk at that speed, which sees
  // each contact whole before it plants it, leaves 1.1 cm; this walk, turning as it speeds up,
  // 1.6 cm, one frame before the toe lets go).
  int held[2] = {0, 0}, keys = 0;
  for (const WalkKey& k : s.rec.keys) {
    if (k.time < 6.0) continue;
    ++keys;
    for (int f = 0; f < 2; ++f) held[f] += k.lock_weight[f] == 1.0;
  }
  ASSERT_GT(keys, 100);
  for (int f = 0; f < 2; ++f) EXPECT_GT(held[f], 0.3 * keys) << "foot " << f;
  BezierPath line;
  ASSERT_TRUE(PathPreset("line", &line));
  SynthOptions o;
  o.speed = 1.6;
  Walk baked;
  std::string err;
  ASSERT_TRUE(SynthesizeWalk(Model(), line, o, &baked, &err)) << err;
  const double streamed = HeldToeDrift(s.rec, 6.0), baked_drift = HeldToeDrift(baked, 0.0);
  EXPECT_LT(baked_drift, 0.02);
  EXPECT_LT(streamed, 0.02) << "streamed " << streamed << ", baked " << baked_drift;
  // Asked to stop, it slows to standing and stays where it stopped.
  c.speed = 0.0;
  StepUntil(&s, c, 16.0);
  EXPECT_NEAR(s.rec.keys.back().walk_weight, 0.0, 1e-9);
  const Eigen::Vector3d stopped = s.rec.keys.back().ground;
  StepUntil(&s, c, 18.0);
  EXPECT_LT((s.rec.keys.back().ground - stopped).norm(), 1e-9);
  EXPECT_EQ(s.rec.model_resets, 0);
}

// A steering change reaches the walker without a jump: the pose from one frame to the next moves
// no more around the change than the walk itself does from frame to frame.
TEST(Locomotion, ASteeringChangeMovesThePoseNoMoreThanTheWalkItself) {
  if (Model().subsystems.empty()) return;
  Steered s = StartStanding();
  SteerControl c;
  c.speed = 1.3;
  StepUntil(&s, c, 5.0);
  const double change = s.state.time;  // the cascade's clock when the control changes
  c.heading = -2.5;                    // a sharp right turn, slower
  c.speed = 0.9;
  StepUntil(&s, c, 10.0);
  auto max_move = [&](double from, double to) {
    double most = 0.0;
    Pose a, b;
    for (double t = from; t + 1.0 / 30 <= to; t += 1.0 / 30) {
      s.rec.Sample(t, &a);
      s.rec.Sample(t + 1.0 / 30, &b);
      most = std::max(most, MaxJointDistance(s.rec.skeleton, a, b));
    }
    return most;
  };
  const double steady = max_move(3.0, 4.5);
  const double around = max_move(change - 0.5, change + 2.0);
  EXPECT_LT(around, 1.3 * steady) << "steady " << steady << " m, around the change " << around;
}

TEST(Locomotion, ManyWalkersInOneCallStepAsEachAlone) {
  if (Model().subsystems.empty()) return;
  // Five walkers in one call, their cascade one matrix-matrix product per subsystem: the third
  // steps as it does alone, to the rounding of the products (a product over five columns sums in
  // another order than one over one).
  constexpr int kWalkers = 5;
  std::vector<CharacterState> states(kWalkers);
  std::vector<Walk> recs(kWalkers);
  std::vector<SteerControl> controls(kWalkers);
  std::string err;
  for (int i = 0; i < kWalkers; ++i) {
    ASSERT_TRUE(StartCharacter(Loco(), Eigen::Vector2d(2.0 * i, 0.0), 0.3 * i, 1.0 + 0.2 * i, true,
                               StreamOptions(), 0.0, &states[i], &recs[i], &err))
        << err;
    controls[i].heading = -0.5 * i;
    controls[i].speed = 1.0 + 0.2 * i;
  }
  Steered alone;
  ASSERT_TRUE(StartCharacter(Loco(), Eigen::Vector2d(4.0, 0.0), 0.6, 1.4, true, StreamOptions(),
                             0.0, &alone.state, &alone.rec, &err));
  StepBatch batch;
  for (int k = 0; k < 200; ++k) {
    Step(Loco(), &states, controls, &recs, &batch);
    Step(Loco(), &alone.state, controls[2], &alone.rec);
  }
  ASSERT_EQ(recs[2].steps(), alone.rec.steps());
  ASSERT_GT(alone.rec.steps(), 150);
  double worst = 0.0;
  for (int k = 0; k < alone.rec.steps(); ++k) {
    const WalkKey& a = recs[2].keys[k];
    const WalkKey& b = alone.rec.keys[k];
    worst = std::max(worst, (a.pose.root - b.pose.root).norm());
    for (int j = 0; j < kNumJoints; ++j)
      worst = std::max(worst, a.pose.local[j].angularDistance(b.pose.local[j]));
    EXPECT_EQ(a.contact, b.contact) << k;
  }
  EXPECT_LT(worst, 1e-9) << "metres or radians";
  for (int i = 1; i < kWalkers; ++i)
    EXPECT_GT((recs[i - 1].keys.back().ground - recs[i].keys.back().ground).norm(), 1.0) << i;
}

TEST(Locomotion, ABlownUpWalkerInABatchLeavesTheOthersAlone) {
  if (Model().subsystems.empty()) return;
  // One walker's state poisoned in the middle of a batch: it is reset to its reference (and
  // counted), the others step as they did.
  std::vector<CharacterState> states(3), clean(3);
  std::vector<Walk> recs(3), clean_recs(3);
  std::vector<SteerControl> controls(3, SteerControl{0.2, 1.3});
  std::string err;
  for (int i = 0; i < 3; ++i) {
    ASSERT_TRUE(StartCharacter(Loco(), Eigen::Vector2d(3.0 * i, 0.0), 0.0, 1.3, true,
                               StreamOptions(), 0.0, &states[i], &recs[i], &err));
    clean[i] = states[i];
    clean_recs[i] = recs[i];
  }
  StepBatch batch, clean_batch;
  for (int k = 0; k < 60; ++k) {
    if (k == 20) states[1].cascade.x[1].setConstant(std::nan(""));
    Step(Loco(), &states, controls, &recs, &batch);
    Step(Loco(), &clean, controls, &clean_recs, &clean_batch);
  }
  EXPECT_GT(states[1].cascade.resets(), 0);
  EXPECT_EQ(states[0].cascade.resets(), 0);
  EXPECT_EQ(states[2].cascade.resets(), 0);
  for (int i : {0, 2}) {
    ASSERT_EQ(recs[i].steps(), clean_recs[i].steps());
    for (int k = 0; k < recs[i].steps(); ++k)
      EXPECT_EQ(recs[i].keys[k].pose.root, clean_recs[i].keys[k].pose.root) << i << " " << k;
  }
  for (const WalkKey& key : recs[1].keys) EXPECT_TRUE(key.pose.root.allFinite());
}

TEST(Locomotion, BadStartsAreRefusedAndBadControlsStayFinite) {
  if (Model().subsystems.empty()) return;
  CharacterState state;
  Walk rec;
  std::string err;
  const double nan = std::numeric_limits<double>::quiet_NaN();
  EXPECT_FALSE(StartCharacter(Loco(), Eigen::Vector2d(nan, 0.0), 0.0, 1.3, false, StreamOptions(),
                              0.0, &state, &rec, &err));
  EXPECT_NE(err.find("finite"), std::string::npos) << err;
  LocomotionModel unbuilt;
  EXPECT_FALSE(StartCharacter(unbuilt, Eigen::Vector2d::Zero(), 0.0, 1.3, false, StreamOptions(),
                              0.0, &state, &rec, &err));
  WalkModel empty;
  EXPECT_FALSE(BuildLocomotion(empty, &unbuilt, &err));
  EXPECT_FALSE(err.empty());
  // NaN, infinite and extreme controls: the walker stays a finite walker within the model's
  // speed range.
  Steered s = StartStanding();
  for (const SteerControl c : {SteerControl{nan, nan}, SteerControl{1e300, 1e300},
                               SteerControl{-1e300, -5.0}, SteerControl{0.0, 99.0}}) {
    StepUntil(&s, c, s.rec.duration + 2.0);
    const WalkKey& k = s.rec.keys.back();
    EXPECT_TRUE(k.pose.root.allFinite() && k.ground.allFinite() && std::isfinite(k.heading));
    EXPECT_LE(s.state.speed, Loco().max_speed + 1e-9);
    EXPECT_GE(s.state.speed, Loco().min_speed - 1e-9);
  }
}

TEST(Locomotion, TheTrackAheadFollowsTheControl) {
  if (Model().subsystems.empty()) return;
  Steered s = StartStanding();
  SteerControl c;
  c.speed = 1.3;
  StepUntil(&s, c, 4.0);
  std::vector<Eigen::Vector2d> track;
  PredictTrack(Loco(), s.state, c, 2.0, 0.1, &track);
  ASSERT_GE(track.size(), 19u);
  EXPECT_EQ(track.front(), s.state.ground);
  const Eigen::Vector2d d = track.back() - track.front();
  EXPECT_NEAR(d.norm(), 2.0 * 1.3, 0.15);
  EXPECT_GT(d.y(), 0.99 * d.norm());
  c.heading = 0.5 * kPi;
  PredictTrack(Loco(), s.state, c, 3.0, 0.1, &track);
  EXPECT_GT(track.back().x() - track.front().x(), 1.0) << "the track turns toward +x";
}

}  // namespace
}  // namespace stride
