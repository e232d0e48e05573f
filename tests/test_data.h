// Where the tests find ../shared/mocap, and the rule for when it is missing: under CI=true a test
// that needs the data fails with a clear message; elsewhere it is skipped.
#ifndef STRIDE_TESTS_TEST_DATA_H_
#define STRIDE_TESTS_TEST_DATA_H_

#include <gtest/gtest.h>

#include <cstdlib>
#include <filesystem>
#include <string>

#include "stride/engine/model_file.h"
#include "stride/engine/walk_export.h"

namespace stride::testing {

inline std::string MocapDir() {
  if (const char* env = std::getenv("STRIDE_MOCAP")) return env;
  return std::string(STRIDE_SHARED_DIR) + "/mocap/cmu";
}

inline bool InCi() {
  const char* ci = std::getenv("CI");
  return ci != nullptr && std::string(ci) == "true";
}

// The bundled model (assets/default_model.json), loaded once; a load failure fails the caller.
inline const WalkModel& DefaultModel() {
  static std::string error;
  static const WalkModel model = [] {
    WalkModel m;
    LoadWalkModel(std::string(STRIDE_SOURCE_DIR) + "/assets/default_model.json", &m, &error);
    return m;
  }();
  if (!error.empty()) ADD_FAILURE() << error;
  return model;
}

// The bundled model's walk along a path preset, sampled at 30 fps (a failure fails the caller).
inline AnimationClip PresetClip(const std::string& preset, bool in_place = false) {
  BezierPath p;
  EXPECT_TRUE(PathPreset(preset, &p)) << preset;
  Walk w;
  std::string err;
  EXPECT_TRUE(SynthesizeWalk(DefaultModel(), p, SynthOptions(), &w, &err)) << err;
  AnimationClip c;
  EXPECT_TRUE(SampleWalk(w, 30.0, in_place, &c, &err)) << err;
  return c;
}

}  // namespace stride::testing

// Use at the top of a test body that reads the CMU clips.
#define STRIDE_REQUIRE_MOCAP()                                                                 \
  do {                                                                                         \
    if (!std::filesystem::exists(::stride::testing::MocapDir() + "/07_01.bvh")) {              \
      if (::stride::testing::InCi()) {                                                         \
        FAIL() << "mocap data missing: expected " << ::stride::testing::MocapDir()             \
               << "/07_01.bvh (../shared/mocap/cmu beside the checkout, or set STRIDE_MOCAP)"; \
      }                                                                                        \
      GTEST_SKIP() << "mocap data not found at " << ::stride::testing::MocapDir();             \
    }                                                                                          \
  } while (0)

#endif  // STRIDE_TESTS_TEST_DATA_H_
