// Cross-check of our multi-experiment PO-MOESP against SLICOT's IB01AD/IB01BD.
#include <gtest/gtest.h>

#include <complex>
#include <cstdio>

#include "slicot_moesp.h"
#include "stride/ident/clip.h"
#include "stride/ident/walk_fit.h"
#include "test_data.h"
#include "test_systems.h"

namespace stride {
namespace {

// Largest distance from each of our eigenvalues to the nearest of SLICOT's.
double EigenvalueDistance(const Eigen::MatrixXd& a, const Eigen::MatrixXd& b) {
  const auto ea = testing::SortedEigenvalues(a), eb = testing::SortedEigenvalues(b);
  double worst = 0.0;
  for (const auto& x : ea) {
    double best = 1e300;
    for (const auto& y : eb) best = std::min(best, std::abs(x - y));
    worst = std::max(worst, best);
  }
  return worst;
}

TEST(SlicotTest, SameEigenvaluesOnSyntheticSystem) {
  const StateSpaceModel truth = testing::RandomStableSystem(6, 2, 3, 11);
  const auto exps = testing::SimulatedExperiments(truth, 4, 400, 0.01, 12);
  const int alpha = 10;
  const StateSpaceModel ours = ModelFromFactorisation(Factorise(exps, alpha), 6, false);
  const testing::SlicotResult ref = testing::SlicotMoesp(exps, alpha, 6);
  // Same projection, same order: the two A matrices are similar up to round-off; with 1 % output
  // noise the only differences are numerical (Cholesky of the Gram matrix vs Householder QR),
  // far below the 1e-6 we allow.
  EXPECT_LT(EigenvalueDistance(ours.A, ref.A), 1e-6);
  const auto sv = Factorise(exps, alpha).singular_values;
  // SLICOT's singular values are those of the same R block (ours are scaled by 1/sqrt(columns)).
  EXPECT_NEAR(sv[0] / sv[5], ref.singular_values[0] / ref.singular_values[5], 1e-6 * sv[0] / sv[5]);
}

TEST(SlicotTest, SameEigenvaluesOnRealChainData) {
  STRIDE_REQUIRE_MOCAP();
  std::vector<Clip> clips;
  for (const char* name : {"02_01", "05_01", "06_01", "07_01", "07_02", "07_03", "07_04", "07_05",
                           "07_06", "07_07", "07_08", "16_11"}) {
    Clip c;
    std::string err;
    ASSERT_TRUE(
        LoadClip(testing::MocapDir() + "/" + name + ".bvh", JointMap::Cmu(), 0.056444, &c, &err))
        << err;
    clips.push_back(std::move(c));
  }
  // The seed-faithful inputs (pelvis rotation only): the phase inputs of the default options are
  // exact sinusoids whose Hankel block is rank-deficient, where SLICOT's QR and our
  // ridge-regularised Cholesky pick different (equally valid) projections.
  const ModelOptions options = SeedFaithfulOptions();
  const TrainingData data = PrepareClips(clips, options);
  const SubsystemIdent ident = PrepareSubsystem(data, options, "left_leg", 8);
  const int n = 6;
  const StateSpaceModel ours = ModelFromFactorisation(ident.factorisation, n, false);
  ASSERT_GT(ident.factorisation.alpha, n) << "SLICOT needs NOBR > N";
  const testing::SlicotResult ref =
      testing::SlicotMoesp(ident.experiments, ident.factorisation.alpha, n);
  // Real chain data is ill-conditioned: the Gram/Cholesky route squares the condition number of
  // the Hankel matrix (plus a 1e-14 relative ridge), where SLICOT uses Householder QR. Measured
  // 2.2e-6 on this data (printed below); 1e-4 bounds it with margin while still catching a real
  // difference (a wrong row order or block moves poles by 0.1 or more).
  const double distance = EigenvalueDistance(ours.A, ref.A);
  std::printf("real left-leg data: largest eigenvalue distance to SLICOT %.3g\n", distance);
  EXPECT_LT(distance, 1e-4);
}

}  // namespace
}  // namespace stride
