#include "stride/engine/batch_synthesizer.h"

#include <gtest/gtest.h>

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
  // Character 0 starts at arc 0 with the reference oscillator state: the synthesizer's walk.
  SynthOptions o;
  o.speed = 1.3;
  o.stand_at_ends = false;
  o.foot_lock = false;
  o.duration = 10.0;
  Walk walk;
  ASSERT_TRUE(SynthesizeWalk(model, circle, o, &walk, &err)) << err;
  EXPECT_NEAR(batch.step_seconds(), walk.step_seconds, 1e-12);
  WorldPose world;
  double worst = 0.0;
  for (int k = 0; k < 200; ++k) {
    batch.Step();
    ForwardKinematics(walk.skeleton, walk.keys[k].pose, &world);
    // Relative to the pelvis (the synthesizer also puts the ground under the feet). The first
    // steps differ by how the sway before the start is taken (extrapolated there, the cycle run
    // backwards here); driven poles <= 0.5 forget it within a few steps.
    if (k < 20) continue;
    for (int j = 1; j < kNumJoints; ++j) {
      const Eigen::Vector3d rel = world.position[j] - world.position[0];
      const Eigen::Vector3f b = batch.JointPosition(0, j) - batch.JointPosition(0, 0);
      worst = std::max(worst, (b.cast<double>() - rel).norm());
    }
    const Eigen::Vector3f p0 = batch.JointPosition(0, 0);
    ASSERT_NEAR(p0.x(), world.position[0].x(), 1e-3) << "step " << k;
    ASSERT_NEAR(p0.z(), world.position[0].z(), 1e-3) << "step " << k;
  }
  EXPECT_LT(worst, 1e-3);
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

}  // namespace
}  // namespace stride
