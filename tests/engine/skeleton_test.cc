#include "stride/engine/skeleton.h"

#include <gtest/gtest.h>

namespace stride {
namespace {

Skeleton UnitSkeleton() {
  Skeleton s;
  for (int j = 0; j < kNumJoints; ++j) {
    s.offsets[j] = Eigen::Vector3d(0, -0.1, 0);
    s.end_offsets[j] = Eigen::Vector3d(0, 0, 0.05);
  }
  return s;
}

TEST(SkeletonTest, TableIsDepthFirstAndChainsCoverTheBody) {
  EXPECT_EQ(kJointParents[0], -1);
  for (int j = 1; j < kNumJoints; ++j) EXPECT_LT(kJointParents[j], j) << kJointNames[j];
  EXPECT_EQ(JointIndex("Neck"), kNeckJoint);
  EXPECT_EQ(JointIndex("Nope"), -1);
  int covered = 1;  // Hips belongs to SP
  for (const ChainSpec& c : Chains()) covered += static_cast<int>(c.joints.size());
  EXPECT_EQ(covered, kNumJoints);
}

TEST(SkeletonTest, ForwardKinematicsComposesRotationsDownTheChain) {
  const Skeleton s = UnitSkeleton();
  Pose pose;
  for (auto& q : pose.local) q = Eigen::Quaterniond::Identity();
  pose.root = Eigen::Vector3d(1, 2, 3);
  // Bend the left hip by 90 degrees about X: the knee then lies along the rotated -Y axis.
  pose.local[1] = Eigen::Quaterniond(Eigen::AngleAxisd(M_PI / 2, Eigen::Vector3d::UnitX()));
  WorldPose w;
  ForwardKinematics(s, pose, &w);
  EXPECT_LT((w.position[1] - Eigen::Vector3d(1, 1.9, 3)).norm(), 1e-12);
  EXPECT_LT((w.position[2] - (w.position[1] + Eigen::Vector3d(0, 0, -0.1))).norm(), 1e-12);
  // The toe tip: end offset (0, 0, 0.05) rotated 90 degrees about X with the leg: along -Y.
  const Eigen::Vector3d tip = EndSitePosition(s, w, 4);
  EXPECT_LT((tip - (w.position[4] + Eigen::Vector3d(0, -0.05, 0))).norm(), 1e-12);
  EXPECT_NEAR(LegLength(s), 0.3, 1e-12);  // knee, ankle, toe bones
}

}  // namespace
}  // namespace stride
