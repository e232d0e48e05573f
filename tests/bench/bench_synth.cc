// Synthesis and export benchmarks: character-frames per second of the batch synthesizer (model
// steps only, with FK and skinning matrices; one core), the single-walk synthesizer, and the
// export of a 60 s walk at 30 fps.
#include <benchmark/benchmark.h>
#include <tiny_gltf.h>

#include <cmath>
#include <cstdio>
#include <cstring>

#include "stride/engine/batch_synthesizer.h"
#include "stride/engine/character.h"
#include "stride/engine/locomotion.h"
#include "stride/engine/mannequin.h"
#include "stride/engine/model_file.h"
#include "stride/engine/synthesizer.h"
#include "stride/engine/walk_export.h"
#include "stride/engine/wander.h"

namespace {

const stride::WalkModel& Model() {
  static const stride::WalkModel model = [] {
    stride::WalkModel m;
    std::string err;
    if (!stride::LoadWalkModel(std::string(STRIDE_SOURCE_DIR) + "/assets/default_model.json", &m,
                               &err)) {
      std::fprintf(stderr, "%s\n", err.c_str());
      std::exit(1);
    }
    return m;
  }();
  return model;
}

stride::BezierPath Preset(const char* name) {
  stride::BezierPath p;
  stride::PathPreset(name, &p);
  return p;
}

// A crowd stepped together: counters give character-frames per second.
void BM_BatchStep(benchmark::State& state) {
  stride::BatchSynthesizer batch;
  std::string err;
  if (!batch.Init(Model(), Preset("figure-eight"), static_cast<int>(state.range(0)), 1.3, &err)) {
    state.SkipWithError(err.c_str());
    return;
  }
  for (auto _ : state) {
    batch.Step();
    benchmark::DoNotOptimize(batch.SkinningMatrices(0));
  }
  state.counters["character_frames_per_s"] = benchmark::Counter(
      static_cast<double>(state.iterations()) * state.range(0), benchmark::Counter::kIsRate);
}
BENCHMARK(BM_BatchStep)
    ->Arg(1)
    ->Arg(16)
    ->Arg(256)
    ->Arg(1000)
    ->Arg(4096)
    ->Arg(10000)
    ->Unit(benchmark::kMicrosecond);

// The streaming core's model, or the benchmark skipped with why.
bool BuildLoco(benchmark::State& state, stride::LocomotionModel* loco) {
  std::string err;
  if (stride::BuildLocomotion(Model(), loco, &err)) return true;
  state.SkipWithError(err.c_str());
  return false;
}

// The streaming core (engine/locomotion.h): N steered walkers, one model step each per call
// (cascade, grounding, foot planner, keys made final); counters give character-steps per second.
void BM_StreamStep(benchmark::State& state) {
  stride::LocomotionModel loco;
  if (!BuildLoco(state, &loco)) return;
  std::string err;
  const int n = static_cast<int>(state.range(0));
  std::vector<stride::CharacterState> walkers(n);
  std::vector<stride::Walk> recordings(n);
  std::vector<stride::SteerControl> controls(n);
  for (int i = 0; i < n; ++i) {
    stride::StartCharacter(loco, Eigen::Vector2d(i % 100, i / 100), 0.1 * i, 1.3, true,
                           stride::StreamOptions(), 0.0, &walkers[i], &recordings[i], &err);
    controls[i] = {0.1 * i + 0.5, 1.3};
  }
  stride::StepBatch batch;
  // Past the start (two strides): keys become final and the planner runs, as in a walk.
  for (int k = 0; k < 64; ++k) stride::Step(loco, &walkers, controls, &recordings, &batch);
  for (stride::Walk& w : recordings) w.keys.clear();
  long steps = 0;
  for (auto _ : state) {
    stride::Step(loco, &walkers, controls, &recordings, &batch);
    ++steps;
    if (steps % 300 == 0)  // the recordings would grow for ever: a viewer keeps what it shows
      for (stride::Walk& w : recordings) w.keys.clear();
  }
  state.counters["character_steps_per_s"] =
      benchmark::Counter(static_cast<double>(state.iterations()) * n, benchmark::Counter::kIsRate);
}
BENCHMARK(BM_StreamStep)->Arg(1)->Arg(1000)->Arg(10000)->Unit(benchmark::kMicrosecond);

// The wandering crowd: one frame (1/30 s) of N walkers planning their way and stepping, on one
// per 5 m^2 (what the viewer's wander mode does each frame); counters give walker-frames per
// second.
void BM_WanderFrame(benchmark::State& state) {
  stride::LocomotionModel loco;
  if (!BuildLoco(state, &loco)) return;
  std::string err;
  const int n = static_cast<int>(state.range(0));
  stride::WanderOptions o;
  o.radius = std::sqrt(n * 5.0 / 3.14159265358979323846);
  stride::WanderCrowd crowd;
  if (!crowd.Init(loco, n, o, &err)) {
    state.SkipWithError(err.c_str());
    return;
  }
  for (int k = 0; k < 150; ++k) crowd.Advance(1.0 / 30);  // past the start, all walking
  for (auto _ : state) crowd.Advance(1.0 / 30);
  state.counters["walker_frames_per_s"] =
      benchmark::Counter(static_cast<double>(state.iterations()) * n, benchmark::Counter::kIsRate);
}
BENCHMARK(BM_WanderFrame)->Arg(24)->Arg(100)->Arg(500)->Unit(benchmark::kMillisecond);

// The single-walk synthesizer (what the viewer and the exports use): a 60 s walk, all model
// steps, foot contacts and plants included; counters give model steps per second.
void BM_SynthesizeWalk60s(benchmark::State& state) {
  const stride::BezierPath path = Preset("figure-eight");
  stride::SynthOptions o;
  o.duration = 60.0;
  stride::Walk walk;
  std::string err;
  for (auto _ : state) {
    if (!stride::SynthesizeWalk(Model(), path, o, &walk, &err)) state.SkipWithError(err.c_str());
    benchmark::DoNotOptimize(walk.keys.data());
  }
  state.counters["steps_per_s"] = benchmark::Counter(
      static_cast<double>(state.iterations()) * walk.steps(), benchmark::Counter::kIsRate);
}
BENCHMARK(BM_SynthesizeWalk60s)->Unit(benchmark::kMillisecond);

// Export of a 60 s walk at 30 fps: synthesis, sampling with foot locking, then a .glb (with the
// mannequin) for Arg 0 or a .bvh for Arg 1.
void BM_Export60s(benchmark::State& state) {
  const stride::BezierPath path = Preset("figure-eight");
  stride::SynthOptions o;
  o.duration = 60.0;
  const bool bvh = state.range(0) == 1;
  const std::string out = bvh ? "/tmp/stride_bench_export.bvh" : "/tmp/stride_bench_export.glb";
  std::string err;
  for (auto _ : state) {
    stride::Walk walk;
    stride::AnimationClip clip;
    if (!stride::SynthesizeWalk(Model(), path, o, &walk, &err) ||
        !stride::SampleWalk(walk, 30.0, false, &clip, &err) ||
        !(bvh ? stride::ExportBvh(clip, out, &err)
              : stride::ExportGltf(clip, stride::BuildMannequin(clip.skeleton), out, &err)))
      state.SkipWithError(err.c_str());
  }
  state.SetLabel(bvh ? "bvh" : "glb");
  std::remove(out.c_str());
}
BENCHMARK(BM_Export60s)->Arg(0)->Arg(1)->Unit(benchmark::kMillisecond);

// A 65-bone character of about 20k triangles: the mannequin (tessellated finer) exported as a
// .glb, with 42 more skin joints (three-bone fingers on each hand, twist bones on the limbs), as
// a game character's skeleton has. Written once; its path is returned.
const std::string& SixtyFiveBoneRig() {
  static const std::string file = [] {
    const std::string out = "/tmp/stride_bench_rig65.glb";
    stride::AnimationClip clip;
    clip.skeleton = Model().skeleton;
    stride::Pose rest;
    rest.local.fill(Eigen::Quaterniond::Identity());
    rest.root = Eigen::Vector3d(0, 1, 0);
    clip.frames = {rest, rest};
    std::string err;
    tinygltf::TinyGLTF io;
    tinygltf::Model m;
    std::string warn;
    if (!stride::ExportGltf(clip, stride::BuildMannequin(clip.skeleton, 1.1), out, &err) ||
        !io.LoadBinaryFromFile(&m, &err, &warn, out)) {
      std::fprintf(stderr, "%s\n", err.c_str());
      std::exit(1);
    }
    tinygltf::Skin& skin = m.skins[0];
    auto node_of = [&](const char* name) {
      for (size_t i = 0; i < m.nodes.size(); ++i)
        if (m.nodes[i].name == name) return static_cast<int>(i);
      std::fprintf(stderr, "no node %s\n", name);
      std::exit(1);
    };
    auto add_bone = [&](int parent, const std::string& name, double x, double y) {
      tinygltf::Node n;
      n.name = name;
      n.translation = {x, y, 0.0};
      m.nodes.push_back(n);
      const int i = static_cast<int>(m.nodes.size()) - 1;
      m.nodes[parent].children.push_back(i);
      skin.joints.push_back(i);
      return i;
    };
    for (const char* hand : {"LeftHand", "RightHand"}) {
      const double side = hand[0] == 'L' ? 1.0 : -1.0;
      for (int f = 0; f < 5; ++f) {
        int at = node_of(hand);
        for (int k = 0; k < 3; ++k)
          at = add_bone(at,
                        std::string(hand) + "Finger" + std::to_string(f) + "_" + std::to_string(k),
                        side * 0.03, 0.01 * (f - 2));
      }
    }
    for (const char* limb :
         {"LeftUpLeg", "RightUpLeg", "LeftLeg", "RightLeg", "LeftArm", "RightArm", "LeftForeArm",
          "RightForeArm", "Spine", "Neck", "Head", "LeftFoot"})
      add_bone(node_of(limb), std::string(limb) + "Twist", 0.0, -0.01);
    // Inverse bind matrices for the new joints (identity: the bench never draws them).
    const tinygltf::Accessor old = m.accessors[skin.inverseBindMatrices];
    const tinygltf::BufferView& view = m.bufferViews[old.bufferView];
    std::vector<float> ibm(16 * skin.joints.size(), 0.0f);
    std::memcpy(ibm.data(), m.buffers[view.buffer].data.data() + view.byteOffset + old.byteOffset,
                16 * sizeof(float) * old.count);
    for (size_t j = old.count; j < skin.joints.size(); ++j)
      for (int d = 0; d < 4; ++d) ibm[16 * j + 5 * d] = 1.0f;
    std::vector<unsigned char>& buf = m.buffers[0].data;
    tinygltf::BufferView v;
    v.buffer = 0;
    v.byteOffset = buf.size();
    v.byteLength = ibm.size() * sizeof(float);
    buf.insert(buf.end(), reinterpret_cast<unsigned char*>(ibm.data()),
               reinterpret_cast<unsigned char*>(ibm.data()) + v.byteLength);
    m.bufferViews.push_back(v);
    tinygltf::Accessor a = old;
    a.bufferView = static_cast<int>(m.bufferViews.size()) - 1;
    a.byteOffset = 0;
    a.count = skin.joints.size();
    m.accessors.push_back(a);
    skin.inverseBindMatrices = static_cast<int>(m.accessors.size()) - 1;
    m.animations.clear();
    if (!io.WriteGltfSceneToFile(&m, out, true, true, false, true)) std::exit(1);
    return out;
  }();
  return file;
}

const stride::Character& Rig65() {
  static const stride::Character c = [] {
    stride::Character out;
    std::string err;
    if (!stride::LoadCharacter(SixtyFiveBoneRig(), stride::WalkBodyOf(Model()), nullptr, &out,
                               &err)) {
      std::fprintf(stderr, "%s\n", err.c_str());
      std::exit(1);
    }
    return out;
  }();
  return c;
}

stride::AnimationClip Walk60s() {
  stride::SynthOptions o;
  o.duration = 60.0;
  stride::Walk walk;
  stride::AnimationClip clip;
  std::string err;
  if (!stride::SynthesizeWalk(Model(), Preset("figure-eight"), o, &walk, &err) ||
      !stride::SampleWalk(walk, 30.0, false, &clip, &err)) {
    std::fprintf(stderr, "%s\n", err.c_str());
    std::exit(1);
  }
  return clip;
}

// Retargeting onto the 65-bone rig, per frame: Arg 0 the rotations only, Arg 1 with the rig's own
// foot plants and leg IK (what the export does). Counters give frames per second.
void BM_RetargetFrame65(benchmark::State& state) {
  const stride::Character& c = Rig65();
  static const stride::AnimationClip clip = Walk60s();
  stride::CharacterClip out;
  for (auto _ : state) {
    stride::RetargetClip(c, clip, state.range(0) == 1, &out);
    benchmark::DoNotOptimize(out.frames.data());
  }
  state.counters["bones"] = static_cast<double>(c.bones.size());
  state.counters["frames_per_s"] = benchmark::Counter(
      static_cast<double>(state.iterations()) * clip.frames.size(), benchmark::Counter::kIsRate);
  state.SetLabel(state.range(0) == 1 ? "with foot IK" : "rotations only");
}
BENCHMARK(BM_RetargetFrame65)->Arg(0)->Arg(1)->Unit(benchmark::kMillisecond);

// A 60 s walk at 30 fps exported on the 65-bone, 20k-triangle character: synthesis, sampling,
// retargeting with the rig's foot IK and the .glb (the user's file read and written again).
void BM_ExportCharacter60s(benchmark::State& state) {
  const stride::Character& c = Rig65();
  const std::string out = "/tmp/stride_bench_character_walk.glb";
  std::string err;
  for (auto _ : state) {
    const stride::AnimationClip clip = Walk60s();
    stride::CharacterClip rig;
    stride::RetargetClip(c, clip, true, &rig);
    if (!stride::ExportCharacterGltf(c, rig, out, &err)) state.SkipWithError(err.c_str());
  }
  tinygltf::TinyGLTF io;
  tinygltf::Model m;
  std::string warn;
  if (io.LoadBinaryFromFile(&m, &err, &warn, c.file)) {
    size_t triangles = 0;
    for (const tinygltf::Mesh& mesh : m.meshes)
      for (const tinygltf::Primitive& p : mesh.primitives)
        if (p.indices >= 0 && p.mode == TINYGLTF_MODE_TRIANGLES)
          triangles += m.accessors[p.indices].count / 3;
    state.counters["triangles"] = static_cast<double>(triangles);
    state.counters["skin_joints"] = static_cast<double>(m.skins[0].joints.size());
  }
  std::remove(out.c_str());
}
BENCHMARK(BM_ExportCharacter60s)->Unit(benchmark::kMillisecond);

}  // namespace

BENCHMARK_MAIN();
