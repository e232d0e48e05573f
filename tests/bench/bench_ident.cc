// Identification benchmarks: the whole fit on the development clips, one order change from the
// stored factorisation, and our PO-MOESP beside SLICOT's on the same data.
#include <benchmark/benchmark.h>

#include <cstdio>
#include <fstream>

#include "../ident/slicot_moesp.h"
#include "stride/engine/model_file.h"
#include "stride/ident/training_pack.h"
#include "stride/ident/walk_fit.h"

namespace {

std::vector<stride::Clip> DevClips() {
  static std::vector<stride::Clip> clips = [] {
    std::vector<stride::Clip> out;
    const char* env = std::getenv("STRIDE_MOCAP");
    const std::string dir = env ? env : std::string(STRIDE_SHARED_DIR) + "/mocap/cmu";
    std::ifstream list(std::string(STRIDE_SOURCE_DIR) + "/assets/training_clips.txt");
    std::string name, err;
    while (list >> name) {
      stride::Clip c;
      if (!stride::LoadClip(dir + "/" + name, stride::JointMap::Cmu(), 0.056444, &c, &err)) {
        std::fprintf(stderr, "%s\n", err.c_str());
        std::exit(1);
      }
      out.push_back(std::move(c));
    }
    return out;
  }();
  return clips;
}

// stride fit on all development clips, every subsystem, without the held-out folds.
void BM_FitAllSubsystems(benchmark::State& state) {
  const auto clips = DevClips();
  stride::FitOptions opts;
  opts.held_out = false;
  for (auto _ : state) benchmark::DoNotOptimize(stride::FitWalkModel(clips, opts, nullptr));
  state.counters["clips"] = static_cast<double>(clips.size());
}
BENCHMARK(BM_FitAllSubsystems)->Unit(benchmark::kMillisecond);

// Factorisation of one chain at a given alpha (the expensive, once-per-alpha part).
void BM_FactoriseLeftLeg(benchmark::State& state) {
  const stride::ModelOptions options;
  const stride::TrainingData data = stride::PrepareClips(DevClips(), options);
  for (auto _ : state) {
    benchmark::DoNotOptimize(
        stride::PrepareSubsystem(data, options, "left_leg", static_cast<int>(state.range(0))));
  }
}
BENCHMARK(BM_FactoriseLeftLeg)->Arg(12)->Arg(25)->Unit(benchmark::kMillisecond);

// One order change: A and C from the stored SVD, B and D by eq. 9 from the stored blocks.
void BM_OrderChangeEq9(benchmark::State& state) {
  const stride::ModelOptions options;
  const stride::TrainingData data = stride::PrepareClips(DevClips(), options);
  const stride::SubsystemIdent ident = stride::PrepareSubsystem(data, options, "left_leg", 25);
  const int n = static_cast<int>(state.range(0));
  for (auto _ : state)
    benchmark::DoNotOptimize(stride::ModelFromFactorisation(ident.factorisation, n, true));
  state.counters["alpha"] = ident.factorisation.alpha;
}
BENCHMARK(BM_OrderChangeEq9)->Arg(10)->Arg(24)->Unit(benchmark::kMillisecond);

// The same chain data through our PO-MOESP and through SLICOT IB01AD/IB01BD (A, C at order n).
// What a viewer order slider does with the shipped training pack: IdentifyOrder (A, C from the
// stored SVD, B and D by least squares, stabilising, warm-up priors) at the model's alpha.
// Arg 0: left_leg, 1: spine; second arg: the order.
void BM_OrderChangeLsFromPack(benchmark::State& state) {
  static const auto data = [] {
    stride::TrainingData d;
    std::string err;
    if (!stride::LoadTrainingPack(std::string(STRIDE_SOURCE_DIR) + "/assets/default_model.pack", &d,
                                  &err)) {
      std::fprintf(stderr, "%s\n", err.c_str());
      std::exit(1);
    }
    return d;
  }();
  stride::WalkModel model;
  std::string err;
  stride::LoadWalkModel(std::string(STRIDE_SOURCE_DIR) + "/assets/default_model.json", &model,
                        &err);
  const std::string name = state.range(0) == 0 ? "left_leg" : "spine";
  stride::SubsystemIdent ident =
      stride::PrepareSubsystem(data, model.options, name, model.Find(name)->alpha);
  for (auto _ : state)
    stride::IdentifyOrder(&ident, model.options, static_cast<int>(state.range(1)));
  state.SetLabel(name);
}
BENCHMARK(BM_OrderChangeLsFromPack)
    ->Args({0, 8})
    ->Args({0, 10})
    ->Args({1, 8})
    ->Args({0, 30})
    ->Unit(benchmark::kMillisecond);

void BM_OursVsSlicot(benchmark::State& state) {
  const stride::ModelOptions options = stride::SeedFaithfulOptions();
  const stride::TrainingData data = stride::PrepareClips(DevClips(), options);
  const stride::SubsystemIdent ident = stride::PrepareSubsystem(data, options, "left_leg", 20);
  const bool slicot = state.range(0) == 1;
  for (auto _ : state) {
    if (slicot) {
      benchmark::DoNotOptimize(
          stride::testing::SlicotMoesp(ident.experiments, ident.factorisation.alpha, 10));
    } else {
      benchmark::DoNotOptimize(stride::ModelFromFactorisation(
          stride::Factorise(ident.experiments, ident.factorisation.alpha), 10, false));
    }
  }
  state.SetLabel(slicot ? "SLICOT IB01AD(Q)+IB01BD" : "stride Factorise+ModelFromFactorisation");
}
BENCHMARK(BM_OursVsSlicot)->Arg(0)->Arg(1)->Unit(benchmark::kMillisecond);

}  // namespace

BENCHMARK_MAIN();
