#include "stride/engine/batch_synthesizer.h"

#include <gtest/gtest.h>

#include "stride/engine/locomotion.h"
#include "stride/engine/model_file.h"
#include "stride/engine/synthesizer.h"
#include "test_data.h"

namespace stride {
namespace {

TEST(BatchSynthesizer, MatchesTheSynthesizerCharacterForCharacter) {
  const WalkModel& model = testing::DefaultModel();
  std::string err;
  BezierPath circle;
  ASSERT_TRUE(PathPreset("circle", &circle));
  BatchSynthesizer batch;
  ASSERT_TRUE(batch.Init(model, circle, 64, 1.3, &err)) << err;
  // Character i starts at arc L i / N, (7 i mod 32) steps along the gait cycle: the synthesizer's
  // walk with that start. Every 9th character is compared, the whole crowd steps together.
  std::vector<int> checked;
  for (int i = 0; i < batch.count(); i += 9) checked.push_back(i);
  std::vector<Walk> walks(checked.size());
  ArcLengthPath arc;
  ASSERT_TRUE(arc.Build(circle, &err)) << err;
  for (size_t c = 0; c < checked.size(); ++c) {
    SynthOptions o;
    o.speed = 1.3;
    o.stand_at_ends = false;
    o.foot_lock = false;
    o.duration = 10.0;
    o.start_arc = arc.length() * checked[c] / batch.count();
    o.start_step = (checked[c] * 7) % model.options.samples_per_stride;
    ASSERT_TRUE(SynthesizeWalk(model, circle, o, &walks[c], &err)) << err;
    EXPECT_NEAR(batch.step_seconds(), walks[c].step_seconds, 1e-12);
  }
  WorldPose world;
  double worst = 0.0;
  for (int k = 0; k < 200; ++k) {
    batch.Step();
    for (size_t c = 0; c < checked.size(); ++c) {
      const int i = checked[c];
      ForwardKinematics(walks[c].skeleton, walks[c].keys[k].pose, &world);
      // Relative to the pelvis (the synthesizer also puts the ground under the feet).
      for (int j = 1; j < kNumJoints; ++j) {
        const Eigen::Vector3d rel = world.position[j] - world.position[0];
        const Eigen::Vector3f b = batch.JointPosition(i, j) - batch.JointPosition(i, 0);
        worst = std::max(worst, (b.cast<double>() - rel).norm());
      }
      const Eigen::Vector3f p0 = batch.JointPosition(i, 0);
      ASSERT_NEAR(p0.x(), world.position[0].x(), 1e-3) << "character " << i << " step " << k;
      ASSERT_NEAR(p0.z(), world.position[0].z(), 1e-3) << "character " << i << " step " << k;
    }
  }
  EXPECT_GE(checked.size(), 7u);
  EXPECT_LT(worst, 1e-5) << worst;  // the cascade in double, the crowd's FK in float
  // The skinning matrices map the bind pose's joint to the joint's world position.
  WorldPose bind;
  BindPose(model.skeleton, &bind);
  for (int j = 0; j < kNumJoints; ++j) {
    const Eigen::Vector4f b(bind.position[j].x(), bind.position[j].y(), bind.position[j].z(), 1);
    const Eigen::Vector4f w = batch.SkinningMatrices(5)[j] * b;
    EXPECT_LT((w.head<3>() - batch.JointPosition(5, j)).norm(), 1e-4);
  }
  EXPECT_FALSE(batch.Init(model, BezierPath(), 4, 1.3, &err));
  EXPECT_FALSE(batch.Init(model, circle, 0, 1.3, &err));
}

TEST(BatchSynthesizer, ABlowUpIsResetPerCharacterAndCounted) {
  WalkModel broken = testing::DefaultModel();
  broken.Find("left_leg")->model.A *= 3.0;
  BezierPath circle;
  ASSERT_TRUE(PathPreset("circle", &circle));
  BatchSynthesizer batch;
  std::string err;
  ASSERT_TRUE(batch.Init(broken, circle, 16, 1.3, &err)) << err;
  for (int k = 0; k < 100; ++k) batch.Step();
  EXPECT_GT(batch.model_resets(), 0);
  for (int i = 0; i < batch.count(); ++i)
    for (int j = 0; j < kNumJoints; ++j) ASSERT_TRUE(batch.JointPosition(i, j).allFinite());
  BatchSynthesizer healthy;
  ASSERT_TRUE(healthy.Init(testing::DefaultModel(), circle, 16, 1.3, &err)) << err;
  for (int k = 0; k < 100; ++k) healthy.Step();
  EXPECT_EQ(healthy.model_resets(), 0);
}

}  // namespace
}  // namespace stride

namespace stride {
namespace {

// Issue 11: a crowd in lanes around one path, its feet on the floor, walking an open path again
// from its start.
TEST(BatchSynthesizer, LanesAroundThePathFeetOnTheFloorAndAnOpenPathAgain) {
  const WalkModel& model = testing::DefaultModel();
  std::string err;
  BezierPath line;
  ASSERT_TRUE(PathPreset("line", &line));
  CrowdLayout layout;
  layout.lanes = 3;
  layout.lane_spacing = 1.0;
  BatchSynthesizer batch;
  ASSERT_TRUE(batch.Init(model, line, 30, 1.3, &err, layout)) << err;
  LocomotionModel loco;
  ASSERT_TRUE(BuildLocomotion(model, &loco, &err)) << err;
  const double start_x = line.points.front().anchor.x();
  double worst_lane = 0.0, worst_floor = 0.0, lowest_z = 1e9, highest_z = -1e9;
  for (int k = 0; k < 20 * 30; ++k) {
    batch.Step();
    for (int i = 0; i < batch.count(); ++i) {
      const double lane = (i % 3) - 1.0;  // metres to the left of the path (+x along +z)
      worst_lane = std::max(worst_lane, std::abs(batch.JointPosition(i, 0).x() - start_x - lane));
      double clearance = 1e9;
      for (int toe : {kLeftToeJoint, kRightToeJoint})
        clearance = std::min({clearance, batch.JointPosition(i, toe).y() - loco.toe_floor,
                              batch.JointPosition(i, toe - 1).y() - loco.ankle_floor});
      if (k > 2) worst_floor = std::max(worst_floor, std::abs(clearance));
      lowest_z = std::min<double>(lowest_z, batch.JointPosition(i, 0).z());
      highest_z = std::max<double>(highest_z, batch.JointPosition(i, 0).z());
      EXPECT_NEAR(batch.Heading(i), 0.0, 1e-6);
    }
  }
  EXPECT_LT(worst_lane, 0.1) << "each character keeps its lane (the pelvis sways a few cm)";
  EXPECT_LT(worst_floor, 0.03) << "the lowest foot is on the floor at every step";
  EXPECT_GT(lowest_z, -0.5);
  EXPECT_LT(highest_z, 10.5) << "past the line's end a character starts again at its start";
  EXPECT_EQ(batch.model_resets(), 0);
}

}  // namespace
}  // namespace stride

namespace stride {
namespace {

// Issue 11: characters on paths of their own, each at its own speed (and cadence), advanced by
// the crowd's clock.
TEST(BatchSynthesizer, MembersWalkTheirOwnPathsAtTheirOwnSpeeds) {
  const WalkModel& model = testing::DefaultModel();
  std::string err;
  BezierPath line, circle;
  ASSERT_TRUE(PathPreset("line", &line));
  ASSERT_TRUE(PathPreset("circle", &circle));
  std::vector<CrowdMember> members(4);
  members[0] = {0, 0.0, 0.0, 1.0, 0};
  members[1] = {0, 1.0, 0.0, 1.6, 5};
  members[2] = {1, 0.0, 0.0, 1.3, 9};
  members[3] = {1, -1.0, 3.0, 1.3, 2};
  BatchSynthesizer batch;
  ASSERT_TRUE(batch.Init(model, {line, circle}, members, &err)) << err;
  EXPECT_NEAR(batch.speed(0), 1.0, 1e-12);
  EXPECT_GT(batch.step_seconds(0), batch.step_seconds(1)) << "a faster walker steps more often";
  const Eigen::Vector3f start0 = batch.JointPosition(0, 0), start1 = batch.JointPosition(1, 0);
  ArcLengthPath circle_arc;
  ASSERT_TRUE(circle_arc.Build(circle, &err));
  double off_circle = 0.0;
  for (int f = 0; f < 5 * 30; ++f) {  // 5 s at 30 frames a second
    batch.Advance(1.0 / 30);
    for (int i : {2, 3}) {
      // The circle walkers keep to their lanes around it (its centre and radius from its arc).
      const Eigen::Vector3f p = batch.JointPosition(i, 0);
      double nearest = 1e9;
      for (double s = 0.0; s < circle_arc.length(); s += 0.05)
        nearest = std::min(nearest,
                           (circle_arc.Sample(s).position - Eigen::Vector2d(p.x(), p.z())).norm());
      off_circle = std::max(off_circle, std::abs(nearest - (i == 3 ? 1.0 : 0.0)));
    }
  }
  EXPECT_NEAR(batch.time(), 5.0, 1e-9);
  // Round the circle a lane goes faster over the ground than its path's speed on the outside,
  // slower on the inside, and its models are driven at that speed: 1.3 (1 - lateral k) m/s with
  // k the circle's curvature (left turns positive) and the lane 1 m to the right.
  const double k = circle_arc.Curvature(1.0, 0.4);
  ASSERT_GT(std::abs(k), 0.1);
  EXPECT_NEAR(batch.speed(3), 1.3, 1e-12);
  EXPECT_NEAR(batch.gait_speed(3), 1.3 * (1.0 + k), 0.03) << "curvature " << k;
  EXPECT_NEAR(batch.gait_speed(2), 1.3, 0.03) << "on the path itself";
  // Along the line (+z): each walked its own speed for 5 s (less a model step), within the sway.
  EXPECT_NEAR(batch.JointPosition(0, 0).z() - start0.z(), 5.0 * 1.0, 0.15);
  EXPECT_NEAR(batch.JointPosition(1, 0).z() - start1.z(), 5.0 * 1.6, 0.15);
  EXPECT_NEAR(batch.JointPosition(1, 0).x() - batch.JointPosition(0, 0).x(), 1.0, 0.1)
      << "the second walks a metre to the left of the line";
  EXPECT_LT(off_circle, 0.12) << "metres off their lane around the circle";
  EXPECT_EQ(batch.model_resets(), 0);
  // Bad members are refused, naming which.
  std::vector<CrowdMember> bad = members;
  bad[2].path = 2;
  EXPECT_FALSE(batch.Init(model, {line, circle}, bad, &err));
  EXPECT_NE(err.find("crowd member 3 walks path 3"), std::string::npos) << err;
  bad = members;
  bad[1].speed = std::nan("");
  EXPECT_FALSE(batch.Init(model, {line, circle}, bad, &err));
  EXPECT_NE(err.find("crowd member 2"), std::string::npos) << err;
  EXPECT_FALSE(batch.Init(model, {line, BezierPath()}, members, &err));
  EXPECT_NE(err.find("crowd path 2"), std::string::npos) << err;
}

}  // namespace
}  // namespace stride
