#include "stride/engine/walk_export.h"

#include <gtest/gtest.h>
#include <tiny_gltf.h>

#include <cmath>
#include <cstring>
#include <filesystem>

#include "stride/engine/exp_map.h"
#include "stride/engine/model_file.h"
#include "stride/ident/clip.h"
#include "test_data.h"

namespace stride {
namespace {

const WalkModel& Model() { return testing::DefaultModel(); }

AnimationClip SCurveClip(bool in_place) { return testing::PresetClip("s-curve", in_place); }

std::string Temp(const std::string& name) { return ::testing::TempDir() + "/" + name; }

// Reads float data of an accessor.
std::vector<float> Floats(const tinygltf::Model& m, int accessor) {
  const tinygltf::Accessor& a = m.accessors[accessor];
  const tinygltf::BufferView& v = m.bufferViews[a.bufferView];
  const int width = tinygltf::GetNumComponentsInType(a.type);
  std::vector<float> out(a.count * width);
  std::memcpy(out.data(), m.buffers[v.buffer].data.data() + v.byteOffset + a.byteOffset,
              out.size() * sizeof(float));
  return out;
}

TEST(WalkExport, GlbHasSkinAnimationAndPath) {
  const AnimationClip clip = SCurveClip(false);
  const SkinnedMesh mesh = BuildMannequin(clip.skeleton);
  const std::string file = Temp("walk_export_test.glb");
  std::string err;
  ASSERT_TRUE(ExportGltf(clip, mesh, file, &err)) << err;
  tinygltf::TinyGLTF loader;
  tinygltf::Model m;
  std::string warn;
  ASSERT_TRUE(loader.LoadBinaryFromFile(&m, &err, &warn, file)) << err;
  EXPECT_EQ(m.asset.generator.rfind("Stride", 0), 0u);
  ASSERT_EQ(m.skins.size(), 1u);
  EXPECT_EQ(m.skins[0].joints.size(), static_cast<size_t>(kNumJoints));
  ASSERT_EQ(m.animations.size(), 1u);
  EXPECT_EQ(m.animations[0].channels.size(), static_cast<size_t>(kNumJoints + 1));
  ASSERT_EQ(m.meshes.size(), 2u);
  EXPECT_EQ(m.meshes[1].primitives[0].mode, TINYGLTF_MODE_LINE_STRIP);
  // Times increase; quaternions are unit and on one hemisphere from key to key.
  const std::vector<float> times = Floats(m, m.animations[0].samplers[0].input);
  ASSERT_EQ(times.size(), clip.frames.size());
  for (size_t i = 1; i < times.size(); ++i) ASSERT_GT(times[i], times[i - 1]);
  for (const tinygltf::AnimationChannel& c : m.animations[0].channels) {
    if (c.target_path != "rotation") continue;
    const std::vector<float> q = Floats(m, m.animations[0].samplers[c.sampler].output);
    for (size_t i = 0; i + 3 < q.size(); i += 4) {
      const float n =
          std::sqrt(q[i] * q[i] + q[i + 1] * q[i + 1] + q[i + 2] * q[i + 2] + q[i + 3] * q[i + 3]);
      ASSERT_NEAR(n, 1.0f, 1e-6f);
      if (i >= 4) {
        const float d =
            q[i] * q[i - 4] + q[i + 1] * q[i - 3] + q[i + 2] * q[i - 2] + q[i + 3] * q[i - 1];
        ASSERT_GE(d, 0.0f) << m.nodes[c.target_node].name << " key " << i / 4;
      }
    }
  }
}

TEST(WalkExport, GltfWritesItsBinBesideIt) {
  const AnimationClip clip = SCurveClip(true);
  const SkinnedMesh mesh = BuildMannequin(clip.skeleton);
  const std::string file = Temp("walk_export_test.gltf");
  std::string err;
  ASSERT_TRUE(ExportGltf(clip, mesh, file, &err)) << err;
  EXPECT_TRUE(std::filesystem::exists(Temp("walk_export_test.bin")));
  tinygltf::TinyGLTF loader;
  tinygltf::Model m;
  std::string warn;
  ASSERT_TRUE(loader.LoadASCIIFromFile(&m, &err, &warn, file)) << err;
  EXPECT_EQ(m.buffers[0].uri, "walk_export_test.bin");
  // In place: a Root joint above the Hips carries the root motion.
  EXPECT_EQ(m.skins[0].joints.size(), static_cast<size_t>(kNumJoints + 1));
  EXPECT_EQ(m.nodes[m.skins[0].joints[0]].name, "Root");
  for (const tinygltf::AnimationChannel& c : m.animations[0].channels) {
    if (m.nodes[c.target_node].name != "Hips" || c.target_path != "translation") continue;
    const std::vector<float> t = Floats(m, m.animations[0].samplers[c.sampler].output);
    float max_lateral = 0;
    for (size_t i = 0; i < t.size(); i += 3)
      max_lateral = std::max({max_lateral, std::abs(t[i]), std::abs(t[i + 2])});
    EXPECT_LT(max_lateral, 0.2f);  // the Hips keep only their sway around the root
  }
}

TEST(WalkExport, FailedExportsSayWhyAndLeaveNothing) {
  const AnimationClip clip = SCurveClip(false);
  const SkinnedMesh mesh = BuildMannequin(clip.skeleton);
  std::string err;
  EXPECT_FALSE(ExportGltf(clip, mesh, "/nonexistent-dir/walk.glb", &err));
  EXPECT_NE(err.find("/nonexistent-dir/walk.glb"), std::string::npos) << err;
  EXPECT_FALSE(std::filesystem::exists("/nonexistent-dir/walk.glb"));
  EXPECT_FALSE(ExportGltf(clip, mesh, Temp("walk.obj"), &err));
  EXPECT_NE(err.find(".glb or .gltf"), std::string::npos) << err;
  AnimationClip empty;
  EXPECT_FALSE(ExportGltf(empty, mesh, Temp("empty.glb"), &err));
  EXPECT_FALSE(std::filesystem::exists(Temp("empty.glb")));
  EXPECT_FALSE(ExportBvh(empty, Temp("empty.bvh"), &err));
  EXPECT_FALSE(std::filesystem::exists(Temp("empty.bvh")));
}

TEST(WalkExport, BvhReadsBackToTheSamePoses) {
  const AnimationClip clip = SCurveClip(false);
  const std::string file = Temp("walk_export_test.bvh");
  std::string err;
  ASSERT_TRUE(ExportBvh(clip, file, &err)) << err;
  Clip back;
  ASSERT_TRUE(LoadClip(file, JointMap::Cmu(), 0.01, &back, &err)) << err;
  ASSERT_EQ(back.frames.size(), clip.frames.size());
  EXPECT_NEAR(back.frame_time, 1.0 / 30, 1e-9);
  double worst_angle = 0, worst_root = 0, worst_offset = 0;
  for (size_t i = 0; i < clip.frames.size(); ++i) {
    for (int j = 0; j < kNumJoints; ++j)
      worst_angle =
          std::max(worst_angle, GeodesicAngle(back.frames[i].local[j], clip.frames[i].local[j]));
    worst_root = std::max(worst_root, (back.frames[i].root - clip.frames[i].root).norm());
  }
  for (int j = 1; j < kNumJoints; ++j)
    worst_offset =
        std::max(worst_offset, (back.skeleton.offsets[j] - clip.skeleton.offsets[j]).norm());
  EXPECT_LT(worst_angle, 1e-6);
  EXPECT_LT(worst_root, 1e-7);
  EXPECT_LT(worst_offset, 1e-7);
}

TEST(WalkExport, CycleLoopsSeamlessly) {
  AnimationClip c;
  std::string err;
  double seam = -1;
  ASSERT_TRUE(CycleClip(Model(), 1.3, 2, 30.0, true, true, &c, &err, &seam)) << err;
  // Two strides at the model's cadence.
  EXPECT_NEAR(c.duration(), 2.0 / Model().cadence.StrideFrequency(1.3), 1e-9);
  EXPECT_NEAR(c.fps, 30.0, 0.5);
  // Steady walking repeats itself: before the seam is closed it is already small.
  EXPECT_LT(seam, 1.0);
  // Played as a loop (frame nf is frame 0), the step across the seam, from the last frame before
  // it to the first, is a step like the others: no joint turns or pelvis moves more than 1.5 times
  // the most it does from one frame to the next inside the cycle.
  const int nf = static_cast<int>(c.frames.size()) - 1;
  ASSERT_GT(nf, 10);
  const Eigen::Vector3d advance = c.path[nf] - c.path[0];
  for (int j = 0; j < kNumJoints; ++j) {
    double inside = 0.0;
    for (int i = 0; i + 1 < nf; ++i)
      inside = std::max(inside, GeodesicAngle(c.frames[i].local[j], c.frames[i + 1].local[j]));
    const double across = GeodesicAngle(c.frames[nf - 1].local[j], c.frames[0].local[j]);
    EXPECT_LE(across, 1.5 * inside + 1e-9) << "joint " << j;
  }
  double inside = 0.0;
  for (int i = 0; i + 1 < nf; ++i)
    inside = std::max(inside, (c.frames[i + 1].root - c.frames[i].root).norm());
  const double across = (c.frames[0].root + advance - c.frames[nf - 1].root).norm();
  EXPECT_LE(across, 1.5 * inside);
  EXPECT_GT(inside, 0.0);
  EXPECT_FALSE(CycleClip(Model(), 1.3, 0, 30.0, true, true, &c, &err));
}

}  // namespace
}  // namespace stride
