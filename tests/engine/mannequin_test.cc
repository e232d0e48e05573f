#include "stride/engine/mannequin.h"

#include <gtest/gtest.h>

#include <map>

#include "stride/engine/model_file.h"
#include "test_data.h"

namespace stride {
namespace {

const Skeleton& ModelSkeleton() { return testing::DefaultModel().skeleton; }

TEST(Mannequin, WeightsAreNormalisedAndIndicesValid) {
  const SkinnedMesh mesh = BuildMannequin(ModelSkeleton());
  ASSERT_GT(mesh.vertices(), 3000);
  ASSERT_GT(mesh.triangles(), 6000);
  ASSERT_EQ(mesh.indices.size() % 3, 0u);
  std::map<int, int> influenced;
  for (int v = 0; v < mesh.vertices(); ++v) {
    float sum = 0;
    for (int k = 0; k < 4; ++k) {
      EXPECT_GE(mesh.weights[v][k], 0.0f);
      EXPECT_LT(mesh.joints[v][k], kNumJoints);
      if (mesh.weights[v][k] > 0) influenced[mesh.joints[v][k]]++;
      sum += mesh.weights[v][k];
    }
    EXPECT_NEAR(sum, 1.0f, 1e-6f);
    EXPECT_NEAR(mesh.normals[v].norm(), 1.0f, 1e-5f);
  }
  // Every joint moves some of the surface; blending near joints gives vertices two influences.
  EXPECT_EQ(influenced.size(), static_cast<size_t>(kNumJoints));
  int blended = 0;
  for (int v = 0; v < mesh.vertices(); ++v) blended += mesh.weights[v][1] > 0.05f;
  EXPECT_GT(blended, mesh.vertices() / 5);
  for (uint32_t i : mesh.indices) ASSERT_LT(i, static_cast<uint32_t>(mesh.vertices()));
}

TEST(Mannequin, SurfacesAreClosedAndFaceOutwards) {
  const SkinnedMesh mesh = BuildMannequin(ModelSkeleton());
  // Closed: every edge is shared by exactly two triangles, once in each direction.
  std::map<std::pair<uint32_t, uint32_t>, int> edges;
  for (size_t t = 0; t < mesh.indices.size(); t += 3) {
    for (int e = 0; e < 3; ++e) edges[{mesh.indices[t + e], mesh.indices[t + (e + 1) % 3]}]++;
  }
  for (const auto& [e, n] : edges) {
    ASSERT_EQ(n, 1) << "edge " << e.first << "-" << e.second;
    ASSERT_EQ(edges.count({e.second, e.first}), 1u) << "open edge " << e.first << "-" << e.second;
  }
  // Outwards: the signed volume is positive and near that of a person (40 to 120 litres).
  double volume = 0;
  for (size_t t = 0; t < mesh.indices.size(); t += 3) {
    const Eigen::Vector3d a = mesh.positions[mesh.indices[t]].cast<double>();
    const Eigen::Vector3d b = mesh.positions[mesh.indices[t + 1]].cast<double>();
    const Eigen::Vector3d c = mesh.positions[mesh.indices[t + 2]].cast<double>();
    volume += a.dot(b.cross(c)) / 6.0;
  }
  EXPECT_GT(volume, 0.04);
  EXPECT_LT(volume, 0.12);
}

TEST(Mannequin, SkinningMatchesRigidMotionAndIsIdentityAtBind) {
  const Skeleton sk = ModelSkeleton();
  const SkinnedMesh mesh = BuildMannequin(sk);
  WorldPose bind;
  BindPose(sk, &bind);
  std::array<Eigen::Matrix4f, kNumJoints> m;
  SkinningMatrices(mesh, bind, &m);
  for (const Eigen::Matrix4f& x : m) EXPECT_LT((x - Eigen::Matrix4f::Identity()).norm(), 1e-5f);
  // Whole-body rigid motion: every vertex moves rigidly.
  Pose pose;
  for (auto& q : pose.local) q.setIdentity();
  const Eigen::Quaterniond r(Eigen::AngleAxisd(0.7, Eigen::Vector3d(0.2, 1, 0.1).normalized()));
  pose.local[0] = r;
  pose.root = Eigen::Vector3d(1.0, 0.9, -2.0);
  WorldPose world;
  ForwardKinematics(sk, pose, &world);
  SkinningMatrices(mesh, world, &m);
  std::vector<Eigen::Vector3f> pos(mesh.vertices()), nrm(mesh.vertices());
  ASSERT_TRUE(SkinVertices(mesh, m, &pos, &nrm));
  for (int v = 0; v < mesh.vertices(); v += 17) {
    const Eigen::Vector3d want = r * mesh.positions[v].cast<double>() + pose.root;
    EXPECT_LT((pos[v].cast<double>() - want).norm(), 1e-5);
    EXPECT_LT((nrm[v].cast<double>() - r * mesh.normals[v].cast<double>()).norm(), 1e-5);
  }
  // A bent knee moves the shank's vertices and leaves the other leg alone.
  pose.local[2] = Eigen::Quaterniond(Eigen::AngleAxisd(1.0, Eigen::Vector3d::UnitX()));
  ForwardKinematics(sk, pose, &world);
  SkinningMatrices(mesh, world, &m);
  std::vector<Eigen::Vector3f> bent(mesh.vertices()), bn(mesh.vertices());
  ASSERT_TRUE(SkinVertices(mesh, m, &bent, &bn));
  int moved_left = 0, moved_right = 0;
  for (int v = 0; v < mesh.vertices(); ++v) {
    const bool moved = (bent[v] - pos[v]).norm() > 1e-3f;
    if (mesh.joints[v][0] == 3) moved_left += moved;   // left foot
    if (mesh.joints[v][0] == 7) moved_right += moved;  // right foot
  }
  EXPECT_GT(moved_left, 50);
  EXPECT_EQ(moved_right, 0);
  std::vector<Eigen::Vector3f> wrong(3);
  EXPECT_FALSE(SkinVertices(mesh, m, &wrong, &wrong));
}

}  // namespace
}  // namespace stride
