// The procedural skinned mannequin: smooth closed bodies of revolution per body segment, sized from
// the model's skeleton, with up to four joint influences per vertex blended near the joints; and
// linear-blend skinning (the CPU reference of what the viewer's vertex shader does).
#ifndef STRIDE_ENGINE_MANNEQUIN_H_
#define STRIDE_ENGINE_MANNEQUIN_H_

#include <Eigen/Core>
#include <array>
#include <cstdint>
#include <vector>

#include "stride/engine/skeleton.h"

namespace stride {

// A skinned triangle mesh in the bind pose (every joint rotation identity, pelvis at the origin;
// Y up, Z forward). Weights are sorted, non-negative and sum to 1.
struct SkinnedMesh {
  std::vector<Eigen::Vector3f> positions, normals;
  std::vector<std::array<uint16_t, 4>> joints;
  std::vector<Eigen::Vector4f> weights;
  std::vector<uint32_t> indices;  // triangles, counter-clockwise seen from outside
  std::array<Eigen::Matrix4f, kNumJoints> inverse_bind;  // world-from-joint in bind pose, inverted
  int vertices() const { return static_cast<int>(positions.size()); }
  int triangles() const { return static_cast<int>(indices.size() / 3); }
};

// Builds the mannequin of `skeleton`. `detail` scales the tessellation (1: about 8.8k vertices,
// 17k triangles for the default model; under 0.3, a far crowd's, down to 368 triangles).
SkinnedMesh BuildMannequin(const Skeleton& skeleton, double detail = 1.0);

// World positions of the bind pose's joints (FK of the identity pose at the origin).
void BindPose(const Skeleton& skeleton, WorldPose* world);

// The 23 skinning matrices of a posed skeleton: world(j) * inverse_bind(j).
void SkinningMatrices(const SkinnedMesh& mesh, const WorldPose& world,
                      std::array<Eigen::Matrix4f, kNumJoints>* out);

// Linear-blend skinning on the CPU: posed positions and normals (normals renormalised).
// `positions` and `normals` must have mesh.vertices() entries; returns false otherwise.
bool SkinVertices(const SkinnedMesh& mesh, const std::array<Eigen::Matrix4f, kNumJoints>& matrices,
                  std::vector<Eigen::Vector3f>* positions, std::vector<Eigen::Vector3f>* normals);

}  // namespace stride

#endif  // STRIDE_ENGINE_MANNEQUIN_H_
