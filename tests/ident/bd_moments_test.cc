// B and D from lagged moments agree with the exact least-squares pass for models whose impulse
// response dies out within the lags, and the moments reject what they cannot serve.
#include "stride/ident/bd_moments.h"

#include <gtest/gtest.h>

#include <cmath>
#include <random>
#include <utility>
#include <vector>

#include "stride/engine/state_space_model.h"
#include "test_systems.h"

namespace stride {
namespace {

TEST(BdMoments, MatchTheExactLeastSquaresForShortImpulseResponses) {
  for (unsigned seed : {1u, 2u, 3u}) {
    StateSpaceModel truth = testing::RandomStableSystem(6, 3, 4, seed);
    truth.A *= 0.5 / SpectralRadius(truth.A);  // every pole within 0.5, as the driven models
    // Experiments of different lengths, with noise (the least-squares solution is not exact).
    std::vector<Experiment> exps = testing::SimulatedExperiments(truth, 4, 150, 0.05, seed);
    exps[1].u.conservativeResize(70, Eigen::NoChange);
    exps[1].y.conservativeResize(70, Eigen::NoChange);
    const int lags = BdLags(0.5);
    ASSERT_GT(lags, 0);
    const BdMoments mo = BdMomentsOf(exps, lags);
    Eigen::MatrixXd b_exact, d_exact, b_fast, d_fast;
    BdLeastSquares(exps, truth.A, truth.C, &b_exact, &d_exact);
    BdLeastSquaresFromMoments(mo, truth.A, truth.C, &b_fast, &d_fast);
    // The impulse response is cut where it has fallen to 1e-6 (BdLags): equal to about that.
    EXPECT_LT((b_fast - b_exact).norm(), 1e-5 * b_exact.norm()) << "seed " << seed;
    EXPECT_LT((d_fast - d_exact).norm(), 1e-5 * d_exact.norm()) << "seed " << seed;
    // And both near the truth (noise 0.05).
    EXPECT_LT((d_fast - truth.D).norm(), 0.05 * truth.D.norm() + 0.05) << "seed " << seed;
  }
}

// Issue 12, bug 5: a large order's B and D take seconds; the viewer's progress bar hears how far
// they are (it sat at 0 % for the whole of a 14 s order change).
// The products (C A^k)^T C A^l go through a basis of the span of the C A^k (at most n of them):
// it must hold for an order far above the outputs, and for a mode the outputs do not see.
TEST(BdMoments, MatchTheExactLeastSquaresWhenTheOrderIsFarAboveTheOutputs) {
  for (const bool unobservable : {false, true}) {
    StateSpaceModel truth = testing::RandomStableSystem(9, 3, 2, 7u);
    truth.A *= 0.8 / SpectralRadius(truth.A);
    if (unobservable) {  // a state the outputs never see, with its own pole
      truth.A.row(8).setZero();
      truth.A.col(8).setZero();
      truth.A(8, 8) = 0.6;
      truth.C.col(8).setZero();
    }
    std::vector<Experiment> exps = testing::SimulatedExperiments(truth, 3, 200, 0.05, 7u);
    const BdMoments mo = BdMomentsOf(exps, BdLags(0.8));
    Eigen::MatrixXd b_exact, d_exact, b_fast, d_fast;
    BdLeastSquares(exps, truth.A, truth.C, &b_exact, &d_exact, nullptr, 1e-3);
    BdLeastSquaresFromMoments(mo, truth.A, truth.C, &b_fast, &d_fast, 1e-3);
    EXPECT_LT((b_fast - b_exact).norm(), 1e-5 * b_exact.norm()) << unobservable;
    EXPECT_LT((d_fast - d_exact).norm(), 1e-5 * d_exact.norm()) << unobservable;
  }
}

// The models an order change solves for are in the real modal form Stabilise leaves (1 x 1 and
// 2 x 2 rotation-scaling blocks): their B block goes through the powers' n sequences instead of
// every lag pair. Both ways give the exact pass's B and D, with a real pole, a repeated one (two
// real poles pulled to the same limit) and complex pairs; any other basis takes the lag pairs.
TEST(BdMoments, TheModalFormAndAnyOtherBasisGiveTheExactPassesBAndD) {
  for (const auto& [seed, radius] : {std::pair{3u, 0.8}, {5u, 0.8}, {7u, 0.9}}) {
    // Two pairs, one real pole, and two real poles at the same radius (as the pelvis model has),
    // at the default limits of the spine (0.8) and the legs and pelvis (0.9, 132 lags).
    StateSpaceModel modal = testing::RandomStableSystem(7, 3, 4, seed);
    modal.A.setZero();
    auto pair = [&modal](int c, double r, double angle) {
      modal.A.block<2, 2>(c, c) << r * std::cos(angle), r * std::sin(angle), -r * std::sin(angle),
          r * std::cos(angle);
    };
    pair(0, radius, 0.4);
    pair(2, 0.7, 1.9);
    modal.A(4, 4) = -0.5;
    modal.A(5, 5) = radius;
    modal.A(6, 6) = radius;
    std::vector<Experiment> exps = testing::SimulatedExperiments(modal, 4, 300, 0.05, seed);
    exps[3].u.conservativeResize(50, Eigen::NoChange);  // shorter than the lags
    exps[3].y.conservativeResize(50, Eigen::NoChange);
    const BdMoments mo = BdMomentsOf(exps, BdLags(radius));
    // Another basis of the same model: A is no longer block diagonal.
    const Eigen::MatrixXd t = Eigen::MatrixXd::Identity(7, 7) + 0.2 * Eigen::MatrixXd::Random(7, 7);
    const Eigen::MatrixXd a_other = t.inverse() * modal.A * t, c_other = modal.C * t;
    for (const bool other : {false, true}) {
      const Eigen::MatrixXd& a = other ? a_other : modal.A;
      const Eigen::MatrixXd& c = other ? c_other : modal.C;
      Eigen::MatrixXd b_exact, d_exact, b_fast, d_fast;
      BdLeastSquares(exps, a, c, &b_exact, &d_exact, nullptr, 1e-3);
      BdLeastSquaresFromMoments(mo, a, c, &b_fast, &d_fast, 1e-3);
      EXPECT_LT((b_fast - b_exact).norm(), 1e-5 * b_exact.norm()) << seed << " other " << other;
      EXPECT_LT((d_fast - d_exact).norm(), 1e-5 * d_exact.norm()) << seed << " other " << other;
    }
  }
}

// Mirror training: each clip's mirror has its inputs with some signs flipped. Such sign twins
// are found, one set of flips for all of them, and their initial states are eliminated in the
// equal-sign blocks only: B and D are the exact pass's, and the same as without the twins. A
// near twin (its inputs off by 1e-6) or a twin with other flips is not taken for one.
TEST(BdMoments, MirroredExperimentsAreSignTwinsAndGiveTheExactPassesBAndD) {
  StateSpaceModel truth = testing::RandomStableSystem(6, 4, 3, 11u);
  truth.A *= 0.8 / SpectralRadius(truth.A);
  std::vector<Experiment> exps = testing::SimulatedExperiments(truth, 4, 150, 0.05, 11u);
  exps[1].u.conservativeResize(70, Eigen::NoChange);
  exps[1].y.conservativeResize(70, Eigen::NoChange);
  exps[2].u.col(2).setZero();  // an input that is zero in a pair: either sign fits it
  exps[2].y = Simulate(truth, Eigen::VectorXd::Zero(6), exps[2].u, 150);
  const Eigen::Vector4d flips(1.0, -1.0, 1.0, -1.0);
  std::mt19937 rng(5);
  std::normal_distribution<double> noise(0.0, 0.05);
  auto twin = [&](const Experiment& e, const Eigen::Vector4d& signs, double off) {
    Experiment t;
    t.u = e.u * signs.asDiagonal();
    t.u(3, 0) += off;
    Eigen::VectorXd x0(6);
    for (int i = 0; i < 6; ++i) x0(i) = 2.0 * noise(rng) / 0.05;
    t.y = Simulate(truth, x0, t.u, static_cast<int>(t.u.rows()));
    for (int i = 0; i < t.y.size(); ++i) t.y.data()[i] += noise(rng);
    return t;
  };
  exps.push_back(twin(exps[0], flips, 0.0));                         // 4: twin of 0
  exps.push_back(twin(exps[1], flips, 0.0));                         // 5: twin of 1
  exps.push_back(twin(exps[2], flips, 0.0));                         // 6: twin of 2
  exps.push_back(twin(exps[3], flips, 1e-6));                        // 7: near twin only
  exps.push_back(twin(exps[3], Eigen::Vector4d(-1, 1, 1, 1), 0.0));  // 8: other flips
  const BdMoments mo = BdMomentsOf(exps, BdLags(0.8));
  ASSERT_EQ(mo.twin_of.size(), exps.size());
  EXPECT_EQ(mo.twin_of, (std::vector<int>{-1, -1, -1, -1, 0, 1, 2, -1, -1}));
  ASSERT_EQ(mo.twin_signs.size(), 4);
  EXPECT_EQ(mo.twin_signs, flips);
  BdMoments plain = mo;
  plain.twin_of.clear();
  Eigen::MatrixXd b_exact, d_exact, b_fast, d_fast, b_plain, d_plain;
  BdLeastSquares(exps, truth.A, truth.C, &b_exact, &d_exact, nullptr, 1e-3);
  BdLeastSquaresFromMoments(mo, truth.A, truth.C, &b_fast, &d_fast, 1e-3);
  BdLeastSquaresFromMoments(plain, truth.A, truth.C, &b_plain, &d_plain, 1e-3);
  EXPECT_LT((b_fast - b_exact).norm(), 1e-5 * b_exact.norm());
  EXPECT_LT((d_fast - d_exact).norm(), 1e-5 * d_exact.norm());
  EXPECT_LT((b_fast - b_plain).norm(), 1e-12 * b_plain.norm());
  EXPECT_LT((d_fast - d_plain).norm(), 1e-12 * d_plain.norm());
  // Twins that cannot be (a later head, a twin's twin) are refused, not read out of range.
  for (const std::vector<int>& bad : {std::vector<int>{-1, -1, -1, -1, 5, 1, 2, -1, -1},
                                      std::vector<int>{-1, -1, -1, -1, 0, 4, 2, -1, -1},
                                      std::vector<int>{-1, -1, -1, -1, 0, 0, 2, -1, -1},
                                      std::vector<int>{-1, -1, 7}}) {
    BdMoments broken = mo;
    broken.twin_of = bad;
    EXPECT_THROW(BdLeastSquaresFromMoments(broken, truth.A, truth.C, &b_plain, &d_plain, 1e-3),
                 std::invalid_argument);
  }
  // Without twins nothing is marked.
  const std::vector<Experiment> lone(exps.begin(), exps.begin() + 4);
  EXPECT_TRUE(BdMomentsOf(lone, BdLags(0.8)).twin_of.empty());
}

TEST(BdMoments, ProgressGoesFromZeroToOneInSteps) {
  StateSpaceModel truth = testing::RandomStableSystem(6, 3, 4, 7u);
  truth.A *= 0.5 / SpectralRadius(truth.A);
  const std::vector<Experiment> exps = testing::SimulatedExperiments(truth, 4, 150, 0.05, 7u);
  const BdMoments mo = BdMomentsOf(exps, BdLags(0.5));
  std::vector<double> heard;
  Eigen::MatrixXd b, d, b_quiet, d_quiet;
  BdLeastSquaresFromMoments(mo, truth.A, truth.C, &b, &d, 1e-14,
                            [&heard](double f) { heard.push_back(f); });
  BdLeastSquaresFromMoments(mo, truth.A, truth.C, &b_quiet, &d_quiet);
  ASSERT_GE(heard.size(), 10u);
  EXPECT_EQ(heard.front(), 0.0);
  EXPECT_EQ(heard.back(), 1.0);
  for (size_t i = 1; i < heard.size(); ++i) EXPECT_GE(heard[i], heard[i - 1]) << i;
  EXPECT_EQ((b - b_quiet).norm(), 0.0) << "listening changes nothing";
}

TEST(BdMoments, LagsFollowTheRadiusAndBadInputIsRefused) {
  EXPECT_EQ(BdLags(0.5), 20);  // 0.5^20 < 1e-6
  EXPECT_EQ(BdLags(0.8), 62);   // the default limit of the spine
  EXPECT_EQ(BdLags(0.9), 132);  // the legs' and SP's
  EXPECT_EQ(BdLags(0.99), 0);  // too slow: the exact pass is used
  EXPECT_EQ(BdLags(1.0), 0);
  EXPECT_EQ(BdLags(-0.1), 0);
  EXPECT_THROW(BdMomentsOf({}, 10), std::invalid_argument);
  const auto exps =
      testing::SimulatedExperiments(testing::RandomStableSystem(2, 1, 1, 4), 1, 50, 0.0, 1);
  EXPECT_THROW(BdMomentsOf(exps, 0), std::invalid_argument);
  EXPECT_THROW(BdMomentsOf(exps, kMaxBdLags + 1), std::invalid_argument);
  const BdMoments mo = BdMomentsOf(exps, 5);
  Eigen::MatrixXd b, d;
  EXPECT_THROW(BdLeastSquaresFromMoments(mo, Eigen::MatrixXd::Identity(2, 2) * 0.3,
                                         Eigen::MatrixXd::Ones(3, 2), &b, &d),
               std::invalid_argument);  // C has 3 rows, the data 1 output
}

}  // namespace
}  // namespace stride
