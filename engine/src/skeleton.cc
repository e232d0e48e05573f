#include "stride/engine/skeleton.h"

namespace stride {

const std::array<const char*, kNumJoints> kJointNames = {
    "Hips",     "LeftUpLeg",     "LeftLeg",      "LeftFoot",     "LeftToeBase", "RightUpLeg",
    "RightLeg", "RightFoot",     "RightToeBase", "LowerBack",    "Spine",       "Spine1",
    "Neck",     "Neck1",         "Head",         "LeftShoulder", "LeftArm",     "LeftForeArm",
    "LeftHand", "RightShoulder", "RightArm",     "RightForeArm", "RightHand"};

const std::array<int, kNumJoints> kJointParents = {-1, 0,  1,  2,  3,  0,  5,  6,  7,  0,  9, 10,
                                                   11, 12, 13, 11, 15, 16, 17, 11, 19, 20, 21};

int JointIndex(const std::string& name) {
  for (int j = 0; j < kNumJoints; ++j) {
    if (name == kJointNames[j]) return j;
  }
  return -1;
}

const std::vector<ChainSpec>& Chains() {
  static const std::vector<ChainSpec> chains = {
      {"left_leg", {1, 2, 3, 4}},         {"right_leg", {5, 6, 7, 8}},
      {"spine", {9, 10, 11, 12, 13, 14}}, {"left_arm", {15, 16, 17, 18}},
      {"right_arm", {19, 20, 21, 22}},
  };
  return chains;
}

void ForwardKinematics(const Skeleton& skeleton, const Pose& pose, WorldPose* out) {
  // Depth-first order: each parent is already done when its child is reached.
  out->rotation[0] = pose.local[0];
  out->position[0] = pose.root;
  for (int j = 1; j < kNumJoints; ++j) {
    const int p = kJointParents[j];
    out->position[j] = out->position[p] + out->rotation[p] * skeleton.offsets[j];
    out->rotation[j] = out->rotation[p] * pose.local[j];
  }
}

Eigen::Vector3d EndSitePosition(const Skeleton& skeleton, const WorldPose& world, int joint) {
  return world.position[joint] + world.rotation[joint] * skeleton.end_offsets[joint];
}

int MirrorJoint(int joint) {
  // Legs 1-4 / 5-8, arms 15-18 / 19-22.
  if (joint >= 1 && joint <= 4) return joint + 4;
  if (joint >= 5 && joint <= 8) return joint - 4;
  if (joint >= 15 && joint <= 18) return joint + 4;
  if (joint >= 19 && joint <= 22) return joint - 4;
  return joint;
}

Skeleton MirrorSkeleton(const Skeleton& skeleton) {
  const auto reflect = [](const Eigen::Vector3d& v) {
    return Eigen::Vector3d(-v.x(), v.y(), v.z());
  };
  Skeleton out;
  for (int j = 0; j < kNumJoints; ++j) {
    out.offsets[j] = reflect(skeleton.offsets[MirrorJoint(j)]);
    out.end_offsets[j] = reflect(skeleton.end_offsets[MirrorJoint(j)]);
  }
  return out;
}

double LegLength(const Skeleton& skeleton) {
  double length = 0.0;
  for (int j : {2, 3, 4}) length += skeleton.offsets[j].norm();
  return length;
}

}  // namespace stride
