#include "stride/engine/synthesizer.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <limits>

#include "stride/engine/exp_map.h"
#include "stride/engine/gait_metrics.h"
#include "stride/engine/model_file.h"
#include "test_data.h"
#include "test_paths.h"

namespace stride {
namespace {

const WalkModel& Model() { return testing::DefaultModel(); }

Walk Synth(const std::string& preset, double speed, double duration, bool lock = true) {
  BezierPath p;
  EXPECT_TRUE(PathPreset(preset, &p));
  SynthOptions o;
  o.speed = speed;
  o.duration = duration;
  o.foot_lock = lock;
  Walk w;
  std::string err;
  EXPECT_TRUE(SynthesizeWalk(Model(), p, o, &w, &err)) << err;
  return w;
}

bool Finite(const Pose& p) {
  if (!p.root.allFinite()) return false;
  for (const auto& q : p.local)
    if (!q.coeffs().allFinite() || std::abs(q.norm() - 1.0) > 1e-6) return false;
  return true;
}

TEST(Synthesizer, EveryPresetGivesFinitePosesAndAnOpenPathEndsStandingAtItsEnd) {
  for (const std::string& name : PathPresetNames()) {
    const Walk w = Synth(name, 1.3, 0.0);
    ASSERT_GT(w.steps(), 10) << name;
    Pose p;
    for (double t = 0; t <= w.duration; t += 1.0 / 30) {
      w.Sample(t, &p);
      ASSERT_TRUE(Finite(p)) << name << " at t = " << t;
    }
  }
  const Walk line = Synth("line", 1.3, 0.0);
  EXPECT_NEAR(line.distance, 10.0, 1e-6);
  EXPECT_NEAR(line.keys.back().walk_weight, 0.0, 1e-9);
  EXPECT_NEAR(line.keys.front().walk_weight, 0.0, 1e-9);
  EXPECT_NEAR(line.keys.back().ground.z(), 10.0, 1e-3);
  // Standing still at the end: the pelvis stops within the path's end +- sway.
  EXPECT_NEAR(line.keys.back().pose.root.z(), 10.0, 0.1);
  // Walking at the chosen speed in the middle.
  const WalkKey& a = line.keys[line.steps() / 2 - 10];
  const WalkKey& b = line.keys[line.steps() / 2 + 10];
  EXPECT_NEAR((b.arc - a.arc) / (b.time - a.time), 1.3, 1e-6);
}

// The knee's bend (degrees from straight) and how far the ankle is ahead of the hip along +z.
void LegShape(const WorldPose& world, int toe, double* knee_deg, double* ankle_ahead) {
  const Eigen::Vector3d hip = world.position[toe - 3], knee = world.position[toe - 2],
                        ankle = world.position[toe - 1];
  *knee_deg =
      57.29578 *
      std::acos(std::clamp((knee - hip).normalized().dot((ankle - knee).normalized()), -1.0, 1.0));
  *ankle_ahead = ankle.z() - hip.z();
}

TEST(Synthesizer, AWalkEndsStandingUprightNotCrouched) {
  // The walk's mean pose keeps the cycle's average knee bend, its feet behind the hips.
  Pose mean;
  MeanPose(Model(), &mean);
  mean.root = Eigen::Vector3d(0.0, 1.0, 0.0);
  WorldPose world;
  ForwardKinematics(Model().skeleton, mean, &world);
  double mean_knee, ahead;
  LegShape(world, kLeftToeJoint, &mean_knee, &ahead);
  EXPECT_GT(mean_knee, 12.0);
  // The standing pose: knees nearly straight, ankles under the hips, toes on the toe floor.
  Pose stand;
  StandingPose(Model(), &stand);
  ForwardKinematics(Model().skeleton, stand, &world);
  double knee;
  for (int toe : {kLeftToeJoint, kRightToeJoint}) {
    LegShape(world, toe, &knee, &ahead);
    EXPECT_LT(knee, 8.0) << kJointNames[toe];
    EXPECT_LT(std::abs(ahead), 0.01) << kJointNames[toe];
    EXPECT_NEAR(world.position[toe].y(), Model().toe_floor_height, 1e-3) << kJointNames[toe];
  }
  // Upright: the head over the hips (the mean leans the trunk).
  const double lean =
      world.position[14].z() - world.position[0].z();  // joint 14 is the head; the walk is along +z
  EXPECT_LT(std::abs(lean), 0.01);
  // At the end of a walk the figure stands so, its feet held on their last plants: knees nearly
  // straight (the plants' soft IK, which keeps a stepping leg out of the singular straight zone,
  // eased them to 17 degrees before it let a standing leg be), ankles under the hips, toes down.
  const Walk line = Synth("line", 1.3, 0.0);
  Pose end;
  line.Sample(line.duration, &end);
  ForwardKinematics(line.skeleton, end, &world);
  for (int toe : {kLeftToeJoint, kRightToeJoint}) {
    LegShape(world, toe, &knee, &ahead);
    EXPECT_LT(knee, 9.0) << kJointNames[toe];
    EXPECT_LT(std::abs(ahead), 0.04) << kJointNames[toe];
    EXPECT_NEAR(world.position[toe].y(), line.toe_floor, 0.005) << kJointNames[toe];
  }
}

TEST(Synthesizer, CadenceFollowsTheModelsRelationAndSpeedIsClamped) {
  for (double v : {1.0, 1.4, 1.8}) {
    const Walk w = Synth("circle", v, 20.0);
    EXPECT_NEAR(w.stride_hz, Model().cadence.StrideFrequency(v), 1e-12);
    EXPECT_NEAR(w.step_seconds, 1.0 / (w.stride_hz * Model().options.samples_per_stride), 1e-12);
    EXPECT_TRUE(w.messages.empty());
  }
  const Walk fast = Synth("circle", 9.0, 10.0);
  EXPECT_NEAR(fast.speed, Model().cadence.max_speed, 1e-12);
  ASSERT_EQ(fast.messages.size(), 1u);
  EXPECT_NE(fast.messages[0].find("outside the training data"), std::string::npos);
}

TEST(Synthesizer, AClosedWalkCanGoOnAndBeContinued) {
  BezierPath p;
  ASSERT_TRUE(PathPreset("circle", &p));
  SynthOptions o;
  o.duration = 20.0;
  o.stop_at_end = false;
  Walk a;
  std::string err;
  ASSERT_TRUE(SynthesizeWalk(Model(), p, o, &a, &err)) << err;
  EXPECT_NEAR(a.keys.front().walk_weight, 0.0, 1e-9);  // blends in from standing
  EXPECT_NEAR(a.keys.back().walk_weight, 1.0, 1e-9);   // but does not stop
  // A continuation from the last key's arc, without blends, starts where the first one is.
  SynthOptions c = o;
  c.stand_at_ends = false;
  c.start_arc = a.keys.back().arc;
  Walk b;
  ASSERT_TRUE(SynthesizeWalk(Model(), p, c, &b, &err)) << err;
  EXPECT_LT((b.keys.front().ground - a.keys.back().ground).norm(), 1e-6);
  EXPECT_LT((b.keys.front().pose.root - a.keys.back().pose.root).norm(), 0.15);  // sway apart
  // On an open path the walk always ends standing at the end.
  ASSERT_TRUE(PathPreset("line", &p));
  o.duration = 0.0;
  ASSERT_TRUE(SynthesizeWalk(Model(), p, o, &a, &err)) << err;
  EXPECT_NEAR(a.keys.back().walk_weight, 0.0, 1e-9);
}

TEST(Synthesizer, RejectsBadInputWithAMessage) {
  BezierPath p;
  Walk w;
  std::string err;
  SynthOptions o;
  EXPECT_FALSE(SynthesizeWalk(Model(), p, o, &w, &err));
  EXPECT_NE(err.find("two points"), std::string::npos) << err;
  ASSERT_TRUE(PathPreset("line", &p));
  o.speed = std::numeric_limits<double>::quiet_NaN();
  EXPECT_FALSE(SynthesizeWalk(Model(), p, o, &w, &err));
  EXPECT_NE(err.find("finite"), std::string::npos) << err;
  WalkModel broken = Model();
  broken.subsystems.pop_back();
  EXPECT_FALSE(SynthesizeWalk(broken, p, SynthOptions(), &w, &err));
  EXPECT_NE(err.find("oscillator"), std::string::npos) << err;
  // Sampling far outside the walk, or at NaN, stays finite.
  ASSERT_TRUE(SynthesizeWalk(Model(), p, SynthOptions(), &w, &err)) << err;
  Pose q;
  w.Sample(-5.0, &q);
  EXPECT_TRUE(Finite(q));
  w.Sample(std::numeric_limits<double>::quiet_NaN(), &q);
  EXPECT_TRUE(Finite(q));
}

// An unstable model (a leg's A scaled past the unit circle) and a NaN input (an arm whose input
// mean is NaN): every step that blows up is reset to the reference state and counted, the walk
// stays finite, and its messages name the subsystem.
TEST(Synthesizer, ABlowUpIsResetCountedAndReported) {
  BezierPath p;
  ASSERT_TRUE(PathPreset("line", &p));
  Walk healthy, w;
  std::string err;
  ASSERT_TRUE(SynthesizeWalk(Model(), p, SynthOptions(), &healthy, &err)) << err;
  EXPECT_EQ(healthy.model_resets, 0);
  WalkModel broken = Model();
  broken.Find("left_leg")->model.A *= 3.0;
  broken.Find("right_arm")->input_mean(0) = std::numeric_limits<double>::quiet_NaN();
  ASSERT_TRUE(SynthesizeWalk(broken, p, SynthOptions(), &w, &err)) << err;
  EXPECT_GT(w.model_resets, w.steps()) << "the NaN arm resets at every step, the leg now and then";
  int named = 0;
  for (const std::string& m : w.messages) {
    if (m.find("left_leg") != std::string::npos || m.find("right_arm") != std::string::npos) {
      EXPECT_NE(m.find("reset"), std::string::npos) << m;
      ++named;
    }
  }
  EXPECT_EQ(named, 2);
  for (const WalkKey& k : w.keys) ASSERT_TRUE(Finite(k.pose)) << "t = " << k.time;
  // The untouched chains walk as before (spine: same inputs, same model).
  const int spine_joint = Model().Find("spine")->joints[0];
  for (int k = 0; k < w.steps(); k += 7) {
    EXPECT_LT(
        healthy.keys[k].pose.local[spine_joint].angularDistance(w.keys[k].pose.local[spine_joint]),
        1e-9);
  }
}

TEST(Synthesizer, DisplayRateSamplesAreSmooth) {
  const Walk w = Synth("s-curve", 1.3, 0.0);
  Pose a, b;
  w.Sample(0.0, &a);
  double worst = 0.0;
  std::string where;
  for (double t = 1.0 / 240; t <= w.duration; t += 1.0 / 240) {
    w.Sample(t, &b);
    for (int j = 0; j < kNumJoints; ++j) {
      const double d = GeodesicAngle(a.local[j], b.local[j]);
      if (d > worst) {
        worst = d;
        where = std::string(kJointNames[j]) + " at t = " + std::to_string(t);
      }
    }
    a = b;
  }
  // At 240 fps no joint turns more than 3 degrees from one frame to the next.
  EXPECT_LT(worst * 57.2958, 3.0) << where;
}

TEST(Synthesizer, LegIkReachesTheTargetAndKeepsTheFootOrientation) {
  const Walk w = Synth("line", 1.3, 0.0, false);
  Pose p;
  w.Sample(4.0, &p);
  WorldPose world;
  ForwardKinematics(w.skeleton, p, &world);
  const Eigen::Quaterniond foot = world.rotation[3];
  const Eigen::Vector3d target = world.position[4] + Eigen::Vector3d(0.03, 0.06, 0.02);
  EXPECT_TRUE(SolveLegIk(w.skeleton, 4, target, &p, &world));
  EXPECT_LT((world.position[4] - target).norm(), 1e-6);
  EXPECT_LT(GeodesicAngle(world.rotation[3], foot), 1e-6);
  // Out of reach: stretched toward it, reported.
  EXPECT_FALSE(
      SolveLegIk(w.skeleton, 4, world.position[1] + Eigen::Vector3d(0, -3, 0), &p, &world));
  EXPECT_TRUE(Finite(p));
}

// Issue 8: a walk starts from standing and stops standing without drawing a foot along the floor.
// The blend from standing drew the first step's foot off low, and the blend into standing drew
// the trailing foot forward to its standing place (its last plant behind the body, out of reach):
// whole walks skated 11-22 cm/s, twice their steady part. The feet now step there, lifted.
TEST(Synthesizer, AWalkStartsAndStopsWithStepsNotDrags) {
  for (const char* preset : {"line", "s-curve"}) {
    for (double speed : {1.0, 1.3, 1.75}) {
      const Walk w = Synth(preset, speed, 0.0);
      std::vector<Pose> frames;
      Pose p;
      for (double t = 0.0; t <= w.duration; t += 1.0 / 30.0) {
        w.Sample(t, &p);
        frames.push_back(p);
      }
      const std::string where = std::string(preset) + " at " + std::to_string(speed) + " m/s";
      EXPECT_LT(MeasureFootSkating(w.skeleton, frames, 30.0).mean, 8.0) << where;
      // Frames where a toe is within 2.5 cm of the floor and moves faster than 0.5 m/s.
      int dragged = 0;
      WorldPose a, b;
      for (size_t i = 1; i < frames.size(); ++i) {
        ForwardKinematics(w.skeleton, frames[i - 1], &a);
        ForwardKinematics(w.skeleton, frames[i], &b);
        for (int toe : {kLeftToeJoint, kRightToeJoint}) {
          const Eigen::Vector3d d = b.position[toe] - a.position[toe];
          dragged += b.position[toe].y() < w.toe_floor + 0.025 &&
                     std::hypot(d.x(), d.z()) * 30.0 > 0.5;
        }
      }
      EXPECT_LT(dragged, 10) << where;
      // Standing at the end, each foot where the standing pose puts it, held (a plant).
      const WalkKey& last = w.keys.back();
      EXPECT_EQ(last.walk_weight, 0.0) << where;
      for (int f = 0; f < 2; ++f) {
        EXPECT_TRUE(last.contact[f]) << where << " foot " << f;
        EXPECT_EQ(last.lock_weight[f], 1.0) << where << " foot " << f;
      }
    }
  }
}

TEST(Synthesizer, FootLockingHoldsPlantedToesAndReducesSkating) {
  const Walk w = Synth("circle", 1.3, 30.0);
  std::vector<Pose> locked, free;
  Pose p;
  for (double t = 2.0; t < 28.0; t += 1.0 / 30) {
    w.Sample(t, &p);
    locked.push_back(p);
    w.SampleUnlocked(t, &p);
    free.push_back(p);
  }
  const double with = MeasureFootSkating(w.skeleton, locked, 30).mean;
  const double without = MeasureFootSkating(w.skeleton, free, 30).mean;
  EXPECT_LT(with, 0.6 * without) << "with " << with << " cm/s, without " << without;
  // Within a contact, the toe does not move: exactly where the leg reaches the plant, a few mm at
  // most where soft IK eases a nearly straight leg. Since the pelvis is grounded on the lowest
  // foot (no flight phase), the stance leg is more often near full reach: seen up to 7 mm, 3 mm
  // on average between a key and the next half step, a quarter to a third of the contact keys
  // exact.
  int contact_keys = 0, exact = 0;
  double moved_sum = 0.0;
  WorldPose a, b;
  for (int k = 100; k + 1 < w.steps() - 100; ++k) {
    const WalkKey& x = w.keys[k];
    const WalkKey& y = w.keys[k + 1];
    if (!(x.lock_weight[0] == 1.0 && y.lock_weight[0] == 1.0 &&
          x.lock_target[0] == y.lock_target[0]))
      continue;
    ++contact_keys;
    w.Sample(x.time, &p);
    ForwardKinematics(w.skeleton, p, &a);
    w.Sample(0.5 * (x.time + y.time), &p);
    ForwardKinematics(w.skeleton, p, &b);
    const double moved = (a.position[4] - b.position[4]).norm();
    ASSERT_LT(moved, 8e-3) << "key " << k;
    exact += moved < 1e-4;
    moved_sum += moved;
  }
  EXPECT_GT(contact_keys, 50);
  EXPECT_GT(exact, 0.2 * contact_keys) << exact << " of " << contact_keys;
  EXPECT_LT(moved_sum / contact_keys, 4e-3) << "mean drift of a planted toe";
}

// Issue 8, the feet seen close up: a foot landing toe up (heel strike) was put on the floor by
// its toe with its pitch kept, its heel 2.8-4.2 cm into the floor at worst and over 1 cm in 11-21 %
// of the frames. A planted heel stays within 1 cm (kHeelSink) of a flat foot's height, at every
// speed, on a line and a curve.
TEST(Synthesizer, APlantedHeelStaysOutOfTheFloor) {
  for (const char* preset : {"line", "s-curve"}) {
    for (double speed : {1.0, 1.3, 1.75}) {
      const Walk w = Synth(preset, speed, 0.0);
      double worst = 0.0;
      int locked = 0;
      Pose p;
      WorldPose world;
      for (const WalkKey& k : w.keys) {
        w.Sample(k.time, &p);
        ForwardKinematics(w.skeleton, p, &world);
        for (int f = 0; f < 2; ++f) {
          if (!(k.lock_weight[f] == 1.0 && k.lock_target[f].y() <= w.toe_floor + 1e-9)) continue;
          ++locked;
          const int ankle = f == 0 ? kLeftToeJoint - 1 : kRightToeJoint - 1;
          worst = std::max(worst, w.ankle_floor - world.position[ankle].y());
        }
      }
      EXPECT_GT(locked, 50) << preset << " at " << speed;
      EXPECT_LT(worst, 0.0101) << preset << " at " << speed << " m/s: the heel " << 100 * worst
                               << " cm under a flat foot's";
    }
  }
}

// A 90 degree corner is turned over about two steps, as a walker does: no spin in one step, no
// lunge, and the walk still ends where the path ends; at a slow, a middle and a brisk speed. At
// 1 m/s, with SP's turn input easing towards the pooled samples' 99th percentile (0.76 rad/s, one
// subject's turns), the stance leg froze in mid-stance and two plants were missed (a 1.32 m step
// against 0.66); at 1.3 m/s, with the legs driven at the path's speed instead of the body's over
// the ground (slower where the corner is cut), the poles-within-0.9 model missed one (1.21 m).
TEST(Synthesizer, ACornerIsTurnedWithoutALungeOrASpin) {
  for (const double speed : {1.0, 1.3, 1.6}) {
    SCOPED_TRACE(::testing::Message() << speed << " m/s");
    BezierPath p = testing::CornerPath();
    SynthOptions o;
    o.speed = speed;
    Walk w;
    std::string err;
    ASSERT_TRUE(SynthesizeWalk(Model(), p, o, &w, &err)) << err;
    const double corner_from = 3.5 * 1.3 / speed;  // seconds: the straight before the corner
    double rate = 0.0, longest = 0.0, straight = 0.0;
    Eigen::Vector3d last_plant;
    bool have_plant = false;
    for (int k = 1; k < w.steps(); ++k) {
      rate = std::max(rate, std::abs(w.keys[k].heading - w.keys[k - 1].heading) / w.step_seconds);
      for (int f = 0; f < 2; ++f) {
        if (!w.keys[k].contact[f] || w.keys[k - 1].contact[f]) continue;
        const Eigen::Vector3d plant = w.keys[k].lock_target[f];
        if (have_plant && w.keys[k].walk_weight > 0.999) {
          double& longest_here = w.keys[k].time < corner_from ? straight : longest;
          longest_here = std::max(longest_here, (plant - last_plant).norm());
        }
        last_plant = plant;
        have_plant = true;
      }
    }
    EXPECT_GT(straight, 0.5);
    EXPECT_LT(rate * 180.0 / M_PI, 180.0) << "the body turns at most 180 deg/s";
    EXPECT_LT(longest, 1.1 * straight) << "no lunge into the corner";
    // No jerk and no dip: the turn rate into SP was a step where the path's box-averaged
    // curvature met the corner, and SP's direct gain twisted the pelvis 55 degrees in a frame
    // while the hips dropped 31 cm. At 60 Hz the pelvis now turns at most 2.5 degrees a frame
    // through the corner at each speed, the hips within 0.2 cm of their lowest on the straight.
    WorldPose world;
    Pose pose;
    Eigen::Quaterniond last_pelvis = Eigen::Quaterniond::Identity();
    double pelvis_step = 0.0, lowest_straight = 1e9, lowest_corner = 1e9;
    for (double t = 1.0; t < w.duration - 1.0; t += 1.0 / 60.0) {
      w.Sample(t, &pose);
      ForwardKinematics(w.skeleton, pose, &world);
      if (t > 1.0)
        pelvis_step = std::max(pelvis_step, world.rotation[0].angularDistance(last_pelvis));
      last_pelvis = world.rotation[0];
      double& lowest = t < corner_from ? lowest_straight : lowest_corner;
      lowest = std::min(lowest, world.position[0].y());
    }
    EXPECT_LT(pelvis_step * 180.0 / M_PI, 5.0) << "largest pelvis rotation in a 60 Hz frame";
    EXPECT_GT(lowest_corner, lowest_straight - 0.05) << "the hips dip into the corner";
    Pose end;
    w.Sample(w.duration, &end);
    EXPECT_LT(std::hypot(end.root.x() - 6.0, end.root.z() - 6.0), 0.1);
    std::printf("corner at %.1f m/s: longest step %.3f m (straight %.3f), pelvis %.2f deg a frame, "
                "hips %.1f cm under the straight's lowest\n",
                speed, longest, straight, pelvis_step * 180.0 / M_PI,
                100.0 * (lowest_straight - lowest_corner));
  }
}

TEST(Synthesizer, AnHourOnAClosedPathStaysBoundedWithFeetOnTheGround) {
  const Walk w = Synth("figure-eight", 1.4, 3600.0);
  ASSERT_GT(w.steps(), 90000);
  double lowest = 1e9;
  int window_start = 0;
  double window_min = 1e9, worst_window_min = -1e9;
  WorldPose world;
  for (int k = 0; k < w.steps(); ++k) {
    const WalkKey& key = w.keys[k];
    ASSERT_TRUE(Finite(key.pose)) << "key " << k;
    if (k % 7 != 0) continue;  // a subsample keeps the test quick; it still sees every stride
    Pose p;
    w.Sample(key.time, &p);
    ForwardKinematics(w.skeleton, p, &world);
    const double toe = std::min(world.position[4].y(), world.position[8].y());
    lowest = std::min(lowest, toe);
    window_min = std::min(window_min, toe);
    if (key.time - w.keys[window_start].time > 10.0) {
      worst_window_min = std::max(worst_window_min, window_min);
      window_min = 1e9;
      window_start = k;
    }
  }
  // Never below the planted toe height (locking clamps to the ground), and in every 10 s some
  // toe comes within 2 cm of it.
  EXPECT_GE(lowest, w.toe_floor - 1e-6);
  EXPECT_LT(worst_window_min, w.toe_floor + 0.02);
  // The walk keeps its amplitude: drift of every joint angle within 10 % of the first minute's.
  std::vector<Pose> keys;
  for (const WalkKey& k : w.keys)
    if (k.walk_weight >= 0.999) keys.push_back(k.pose);
  std::string worst;
  EXPECT_LT(AmplitudeDrift(keys, 1.0 / w.step_seconds, 60.0, &worst), 0.10) << worst;
}

// A path's own speeds (slow at its start, fast at its end): cadence and stride follow the speed,
// the step of each key is the cadence's, and the change is smooth.
TEST(Synthesizer, SpeedsAlongThePathChangeCadenceAndStrideSmoothly) {
  BezierPath p = SmoothPathThrough({{0, 0}, {0, 6}, {0, 12}, {0, 18}}, false);
  p.points[0].speed = p.points[1].speed = 1.0;
  p.points[2].speed = p.points[3].speed = 1.7;
  SynthOptions o;
  Walk w;
  std::string err;
  ASSERT_TRUE(SynthesizeWalk(Model(), p, o, &w, &err)) << err;
  EXPECT_FALSE(w.uniform_steps);
  EXPECT_NEAR(w.min_speed, 1.0, 1e-9);
  EXPECT_NEAR(w.max_speed, 1.7, 1e-9);
  EXPECT_NEAR(w.keys.back().arc, 18.0, 0.01);
  const CadenceRelation& cad = Model().cadence;
  // The model step at a key: the cadence at the speed there.
  auto key_at_arc = [&](double arc) {
    int k = 0;
    while (k + 2 < w.steps() && w.keys[k].arc < arc) ++k;
    return k;
  };
  const int early = key_at_arc(3.0), late = key_at_arc(15.0);
  const double dt_early = w.keys[early + 1].time - w.keys[early].time;
  const double dt_late = w.keys[late + 1].time - w.keys[late].time;
  EXPECT_NEAR(dt_early / dt_late, cad.StrideFrequency(1.7) / cad.StrideFrequency(1.0), 0.01);
  // Ground speed over a second around each.
  auto speed_near = [&](int k) {
    const double t = w.keys[k].time;
    return w.ArcAt(t + 0.5) - w.ArcAt(t - 0.5);
  };
  EXPECT_NEAR(speed_near(early), 1.0, 0.03);
  EXPECT_NEAR(speed_near(late), 1.7, 0.03);
  // Strides (from one plant of the left foot to its next): their length and time follow the
  // speed, and every stride of the walk has both feet planting.
  std::vector<std::pair<double, Eigen::Vector3d>> plants;  // onset time, plant
  for (int k = 1; k < w.steps(); ++k)
    if (w.keys[k].contact[0] && !w.keys[k - 1].contact[0] && w.keys[k].walk_weight > 0.99)
      plants.push_back({w.keys[k].time, w.keys[k].lock_target[0]});
  ASSERT_GE(plants.size(), 8u);
  double len_early = 0, len_late = 0, time_early = 0, time_late = 0;
  int n_early = 0, n_late = 0;
  for (size_t i = 1; i < plants.size(); ++i) {
    const double len = (plants[i].second - plants[i - 1].second).norm();
    const double z = plants[i].second.z();
    if (z < 5.0) {
      len_early += len;
      time_early += plants[i].first - plants[i - 1].first;
      ++n_early;
    } else if (z > 13.0) {
      len_late += len;
      time_late += plants[i].first - plants[i - 1].first;
      ++n_late;
    }
  }
  ASSERT_GT(n_early, 0);
  ASSERT_GT(n_late, 0);
  EXPECT_NEAR(len_early / n_early, 1.0 / cad.StrideFrequency(1.0), 0.12);
  EXPECT_NEAR(len_late / n_late, 1.7 / cad.StrideFrequency(1.7), 0.15);
  EXPECT_NEAR(time_early / n_early, 1.0 / cad.StrideFrequency(1.0), 0.1);
  EXPECT_NEAR(time_late / n_late, 1.0 / cad.StrideFrequency(1.7), 0.1);
  // Smooth at display rate: from one 240 fps frame to the next no joint turns more than it does
  // in a walk at the fastest of these speeds (the change of speed adds no jump).
  auto worst_turn = [](const Walk& walk) {
    Pose a, b;
    walk.Sample(0.0, &a);
    double worst = 0.0;
    for (double t = 1.0 / 240; t <= walk.duration; t += 1.0 / 240) {
      walk.Sample(t, &b);
      EXPECT_TRUE(Finite(b));
      for (int j = 0; j < kNumJoints; ++j)
        worst = std::max(worst, GeodesicAngle(a.local[j], b.local[j]));
      a = b;
    }
    return worst;
  };
  BezierPath one = p;
  for (PathPoint& q : one.points) q.speed = 0.0;
  SynthOptions fast;
  fast.speed = 1.7;
  Walk steady;
  ASSERT_TRUE(SynthesizeWalk(Model(), one, fast, &steady, &err)) << err;
  EXPECT_LT(worst_turn(w), 1.05 * worst_turn(steady));
  // Out of the model's range: clamped, and said.
  p.points[3].speed = 3.0;
  ASSERT_TRUE(SynthesizeWalk(Model(), p, o, &w, &err)) << err;
  EXPECT_NEAR(w.max_speed, cad.max_speed, 1e-9);
  bool said = false;
  for (const std::string& m : w.messages) said = said || m.find("point 3: speed 3.00") == 0;
  EXPECT_TRUE(said);
}

// Slowing in curves: the figure-eight's loops are walked slower than its crossing, at a lower
// cadence; a closed walk so made goes on as any other.
TEST(Synthesizer, CurvesSlowTheWalkWhenAsked) {
  BezierPath p;
  ASSERT_TRUE(PathPreset("figure-eight", &p));
  ArcLengthPath arc;
  ASSERT_TRUE(arc.Build(p, nullptr));
  SynthOptions o;
  o.speed = 1.6;
  o.duration = 40.0;
  o.curve_accel = 1.0;
  Walk w;
  std::string err;
  ASSERT_TRUE(SynthesizeWalk(Model(), p, o, &w, &err)) << err;
  EXPECT_FALSE(w.uniform_steps);
  EXPECT_LT(w.min_speed, 1.3);
  EXPECT_NEAR(w.max_speed, 1.6, 1e-9);
  double v_curve = 0, v_straight = 0, dt_curve = 0, dt_straight = 0;
  int n_curve = 0, n_straight = 0;
  for (int k = 1; k + 1 < w.steps(); ++k) {
    const WalkKey& key = w.keys[k];
    if (key.walk_weight < 0.99) continue;
    const double kappa = std::abs(arc.Curvature(std::fmod(key.arc, arc.length()), 0.4));
    const double v =
        (w.keys[k + 1].arc - w.keys[k - 1].arc) / (w.keys[k + 1].time - w.keys[k - 1].time);
    const double dt = w.keys[k + 1].time - key.time;
    if (kappa > 0.5) {
      v_curve += v;
      dt_curve += dt;
      ++n_curve;
    } else if (kappa < 0.05) {
      v_straight += v;
      dt_straight += dt;
      ++n_straight;
    }
  }
  ASSERT_GT(n_curve, 20);
  ASSERT_GT(n_straight, 20);
  EXPECT_LT(v_curve / n_curve, v_straight / n_straight - 0.2);
  EXPECT_GT(dt_curve / n_curve, dt_straight / n_straight);  // a lower cadence
  int resets = w.model_resets;
  EXPECT_EQ(resets, 0);
  // At one speed with no slowing the walk is the uniform one.
  o.curve_accel = 0.0;
  ASSERT_TRUE(SynthesizeWalk(Model(), p, o, &w, &err)) << err;
  EXPECT_TRUE(w.uniform_steps);
}

}  // namespace
}  // namespace stride
