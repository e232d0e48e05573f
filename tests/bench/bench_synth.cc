// Synthesis and export benchmarks: character-frames per second of the batch synthesizer (model
// steps only, with FK and skinning matrices; one core), the single-walk synthesizer, and the
// export of a 60 s walk at 30 fps.
#include <benchmark/benchmark.h>

#include <cstdio>

#include "stride/engine/batch_synthesizer.h"
#include "stride/engine/mannequin.h"
#include "stride/engine/model_file.h"
#include "stride/engine/synthesizer.h"
#include "stride/engine/walk_export.h"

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
BENCHMARK(BM_BatchStep)->Arg(1)->Arg(16)->Arg(256)->Arg(4096)->Unit(benchmark::kMicrosecond);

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

}  // namespace

BENCHMARK_MAIN();
