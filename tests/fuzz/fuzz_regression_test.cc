// Every seed input and every past fuzzer finding, run through the promises of fuzz_checks.h in the
// ordinary (and the sanitizer) build: a fixed finding stays fixed without a fuzzer run.
#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <functional>
#include <iterator>
#include <map>

#include "fuzz/fuzz_checks.h"

namespace stride {
namespace {

const std::map<std::string, std::function<bool(const std::string&)>>& Checks() {
  static const std::map<std::string, std::function<bool(const std::string&)>> checks = {
      {"bvh", fuzz::CheckBvh},   {"model", fuzz::CheckModel}, {"path", fuzz::CheckPath},
      {"pack", fuzz::CheckPack}, {"csv", fuzz::CheckCsv},     {"jointmap", fuzz::CheckJointMap},
      {"character", fuzz::CheckCharacter}};
  return checks;
}

std::string Slurp(const std::filesystem::path& p) {
  std::ifstream in(p, std::ios::binary);
  return std::string(std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>());
}

// Runs every file under tests/fuzz/<set>/<reader>/; returns how many ran.
int RunAll(const std::string& set) {
  const std::filesystem::path root = std::filesystem::path(STRIDE_SOURCE_DIR) / "tests/fuzz" / set;
  int n = 0;
  for (const auto& [reader, check] : Checks()) {
    if (!std::filesystem::exists(root / reader)) continue;
    for (const auto& f : std::filesystem::directory_iterator(root / reader)) {
      EXPECT_TRUE(check(Slurp(f.path()))) << f.path();
      ++n;
    }
  }
  return n;
}

TEST(FuzzRegression, EverySeedKeepsItsReadersPromises) {
  EXPECT_GE(RunAll("corpus"), 14);  // at least two seeds per reader
  for (const auto& [reader, check] : Checks()) {
    EXPECT_TRUE(std::filesystem::exists(std::filesystem::path(STRIDE_SOURCE_DIR) /
                                        "tests/fuzz/corpus" / reader))
        << "no seed corpus for the " << reader << " reader";
  }
}

TEST(FuzzRegression, EveryPastFindingKeepsItsReadersPromises) {
  EXPECT_GE(RunAll("regressions"), 1);
}

// The checks themselves can fail: an accepted input that breaks a promise is caught.
TEST(FuzzRegression, ChecksRejectABrokenPromise) {
  EXPECT_TRUE(fuzz::CheckCsv("u,y\n1,2\n"));
  EXPECT_TRUE(fuzz::NamesFile("fuzz.csv:2: expected", "fuzz.csv"));
  EXPECT_FALSE(fuzz::NamesFile("expected a number", "fuzz.csv"));
}

}  // namespace
}  // namespace stride
