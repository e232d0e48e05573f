#include "stride/ident/po_moesp.h"

#include <gtest/gtest.h>

#include <cmath>

#include "test_systems.h"

namespace stride {
namespace {

using testing::RandomStableSystem;
using testing::SimulatedExperiments;
using testing::SortedEigenvalues;

double MaxEigenvalueError(const Eigen::MatrixXd& a, const Eigen::MatrixXd& b) {
  const auto ea = SortedEigenvalues(a), eb = SortedEigenvalues(b);
  double worst = 0.0;
  for (size_t i = 0; i < ea.size(); ++i) worst = std::max(worst, std::abs(ea[i] - eb[i]));
  return worst;
}

TEST(PoMoespTest, RecoversNoiseFreeSystemFromSeveralExperiments) {
  const StateSpaceModel truth = RandomStableSystem(4, 2, 3, 1);
  const auto exps = SimulatedExperiments(truth, 5, 300, 0.0, 2);
  const MoespFactorisation f = Factorise(exps, 8);
  // The singular values drop by many orders of magnitude after the true order.
  EXPECT_GT(f.singular_values[3] / f.singular_values[4], 1e4);
  EXPECT_EQ(SuggestedOrder(f.singular_values, 10), 4);
  const StateSpaceModel eq9 = ModelFromFactorisation(f, 4);
  EXPECT_LT(MaxEigenvalueError(eq9.A, truth.A), 1e-6);
  // D is basis-invariant, and so are the Markov parameters C A^k B.
  EXPECT_LT((eq9.D - truth.D).norm(), 1e-5);
  EXPECT_LT((eq9.C * eq9.A * eq9.B - truth.C * truth.A * truth.B).norm(), 1e-5);
  StateSpaceModel ls = eq9;
  std::vector<Eigen::VectorXd> x0;
  BdLeastSquares(exps, ls.A, ls.C, &ls.B, &ls.D, &x0);
  EXPECT_LT((ls.D - truth.D).norm(), 1e-6);
  EXPECT_LT((ls.C * ls.B - truth.C * truth.B).norm(), 1e-6);
  // One initial state per experiment reproduces each output exactly.
  for (size_t k = 0; k < exps.size(); ++k) {
    const Eigen::MatrixXd yhat = Simulate(ls, x0[k], exps[k].u, static_cast<int>(exps[k].y.rows()));
    EXPECT_GT(FitPercent(exps[k].y, yhat).minCoeff(), 99.99);
  }
}

TEST(PoMoespTest, ErrorShrinksAsDataGrows) {
  const StateSpaceModel truth = RandomStableSystem(4, 1, 2, 3);
  double previous = 1e9;
  for (int samples : {200, 800, 3200}) {
    const auto exps = SimulatedExperiments(truth, 4, samples, 0.05, 4);
    const StateSpaceModel m = ModelFromFactorisation(Factorise(exps, 10), 4);
    const double err = MaxEigenvalueError(m.A, truth.A);
    EXPECT_LT(err, previous * 1.05) << samples;
    previous = err;
  }
  EXPECT_LT(previous, 0.02);
}

TEST(PoMoespTest, AutonomousOscillatorIsIdentified) {
  // y = sin/cos of two frequencies: an order-4 autonomous system with poles on the unit circle.
  std::vector<Experiment> exps;
  for (int k = 0; k < 3; ++k) {
    Experiment e;
    e.u.resize(200, 0);
    e.y.resize(200, 2);
    for (int t = 0; t < 200; ++t) {
      e.y(t, 0) = std::sin(0.2 * t + k) + 0.3 * std::sin(0.4 * t + 2 * k);
      e.y(t, 1) = std::cos(0.2 * t + k);
    }
    exps.push_back(e);
  }
  StateSpaceModel m = ModelFromFactorisation(Factorise(exps, 10), 4);
  const auto ev = SortedEigenvalues(m.A);
  for (const auto& l : ev) EXPECT_NEAR(std::abs(l), 1.0, 1e-4);
  // Sustaining snaps the harmonics exactly onto the unit circle.
  Stabilise(&m, 0.9, {0.2, 0.4});
  for (const auto& l : SortedEigenvalues(m.A)) EXPECT_NEAR(std::abs(l), 1.0, 1e-12);
}

TEST(PoMoespTest, StabiliseKeepsAnglesAndLimitsModulus) {
  StateSpaceModel m = RandomStableSystem(6, 1, 2, 5);
  m.A *= 1.6;  // some poles now outside the unit circle
  const auto before = SortedEigenvalues(m.A);
  const Eigen::MatrixXd markov_dir = m.C * m.B;
  const double rho = Stabilise(&m, 0.9);
  EXPECT_GT(rho, 0.9);
  EXPECT_LE(SpectralRadius(m.A), 0.9 + 1e-9);
  EXPECT_NEAR((m.C * m.B - markov_dir).norm(), 0.0, 1e-8);  // a change of basis keeps C B
  for (const auto& l : SortedEigenvalues(m.A)) {
    bool matched = false;
    for (const auto& b : before) {
      if (std::abs(std::arg(l) - std::arg(b)) < 1e-6) matched = true;
    }
    EXPECT_TRUE(matched);
  }
}

TEST(PoMoespTest, RejectsBadArguments) {
  const StateSpaceModel truth = RandomStableSystem(2, 1, 1, 6);
  const auto exps = SimulatedExperiments(truth, 1, 50, 0.0, 7);
  EXPECT_THROW(Factorise(exps, 1), std::invalid_argument);
  EXPECT_THROW(Factorise(exps, 30), std::invalid_argument);  // too few columns
  EXPECT_THROW(Factorise({}, 4), std::invalid_argument);
  const MoespFactorisation f = Factorise(exps, 4);
  EXPECT_THROW(ModelFromFactorisation(f, 0), std::invalid_argument);
  EXPECT_THROW(ModelFromFactorisation(f, f.MaxOrder() + 1), std::invalid_argument);
  auto bad = exps;
  bad[0].u.resize(10, 1);
  EXPECT_THROW(Factorise(bad, 4), std::invalid_argument);
}

}  // namespace
}  // namespace stride
