// The 23-joint skeleton of Stride (DESIGN.md section 1), its five kinematic chains, and forward
// kinematics. Joints are stored depth-first: a parent always precedes its children.
#ifndef STRIDE_ENGINE_SKELETON_H_
#define STRIDE_ENGINE_SKELETON_H_

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <array>
#include <string>
#include <vector>

namespace stride {

inline constexpr int kNumJoints = 23;

// CMU BVH names of the 23 joints, depth-first; index 0 is the pelvis (Hips).
extern const std::array<const char*, kNumJoints> kJointNames;
// Parent index of each joint (-1 for Hips).
extern const std::array<int, kNumJoints> kJointParents;

// Index of the joint `name` in kJointNames, or -1.
int JointIndex(const std::string& name);

// One kinematic chain of the paper: the joints it outputs (3 exp-map angles each).
struct ChainSpec {
  const char* name;         // sp/left_leg/... as used in model files and `stride eval`
  std::vector<int> joints;  // output joints
};

// The five chains S1..S5 in cascade order (legs, spine, then arms).
const std::vector<ChainSpec>& Chains();

// Joint index whose rotation drives the arms ("lower neck").
inline constexpr int kNeckJoint = 12;
inline constexpr int kLeftToeJoint = 4;   // LeftToeBase
inline constexpr int kRightToeJoint = 8;  // RightToeBase

// A skeleton: bone offsets of each joint in its parent's frame (metres), plus the end-site
// offset of leaf joints (toe tips, head top, hands; zero where the file has none).
struct Skeleton {
  std::array<Eigen::Vector3d, kNumJoints> offsets;
  std::array<Eigen::Vector3d, kNumJoints> end_offsets;
};

// A pose: local joint rotations and the pelvis position (metres, world frame, Y up).
struct Pose {
  std::array<Eigen::Quaterniond, kNumJoints> local;
  Eigen::Vector3d root = Eigen::Vector3d::Zero();
};

// World transforms of every joint.
struct WorldPose {
  std::array<Eigen::Quaterniond, kNumJoints> rotation;
  std::array<Eigen::Vector3d, kNumJoints> position;
};

// Forward kinematics: world rotation and position of each joint.
void ForwardKinematics(const Skeleton& skeleton, const Pose& pose, WorldPose* out);

// World position of the end site of `joint` (its tip), given a WorldPose.
Eigen::Vector3d EndSitePosition(const Skeleton& skeleton, const WorldPose& world, int joint);

// Length of the left leg from the hip joint to the toe joint along the bones (metres).
double LegLength(const Skeleton& skeleton);

// The joint's left/right partner (LeftLeg <-> RightLeg, ...; the spine's joints are their own).
int MirrorJoint(int joint);
// The skeleton mirrored left to right in the plane x = 0: each joint takes its partner's offsets,
// reflected (x negated).
Skeleton MirrorSkeleton(const Skeleton& skeleton);

}  // namespace stride

#endif  // STRIDE_ENGINE_SKELETON_H_
