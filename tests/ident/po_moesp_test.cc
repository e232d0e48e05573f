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

// The initial state by least squares: the true one where the outputs see every state; where they
// do not (two real poles at the same radius whose outputs are parallel, as Stabilise can leave
// the pelvis model), the least-norm one, with the outputs still matched. A QR's basic solution
// gave such a direction of the bundled pelvis model a state of 1e9, and its warm-up prior a
// variance of 4.5e19.
TEST(PoMoespTest, InitialStateIsTheTrueOneOrTheLeastNormOne) {
  const StateSpaceModel truth = RandomStableSystem(6, 2, 3, 11);
  auto exps = SimulatedExperiments(truth, 3, 120, 0.0, 12);
  exps[2].u.conservativeResize(40, Eigen::NoChange);
  exps[2].y.conservativeResize(40, Eigen::NoChange);
  const std::vector<Eigen::VectorXd> all = InitialStates(truth, exps);
  ASSERT_EQ(all.size(), exps.size());
  for (size_t k = 0; k < exps.size(); ++k) {
    const Eigen::VectorXd x0 = InitialState(truth, exps[k]);
    EXPECT_LT((all[k] - x0).norm(), 1e-12 * (1.0 + x0.norm())) << k;
    // Noise-free: the simulation from it is the experiment.
    const Eigen::MatrixXd y = Simulate(truth, x0, exps[k].u, static_cast<int>(exps[k].y.rows()));
    EXPECT_LT((y - exps[k].y).norm(), 1e-8 * exps[k].y.norm()) << k;
  }

  StateSpaceModel twin;
  twin.A = Eigen::Matrix3d{{0.8, 0.0, 0.0}, {0.0, 0.8, 0.0}, {0.0, 0.0, 0.5}};
  twin.B = Eigen::MatrixXd::Random(3, 2);
  twin.C = Eigen::MatrixXd::Random(2, 3);
  twin.C.col(1) = 2.0 * twin.C.col(0);  // x0 + 2 x1 is all the outputs see of the pair
  twin.D = Eigen::MatrixXd::Random(2, 2);
  Experiment e;
  e.u = Eigen::MatrixXd::Random(60, 2);
  e.y = Simulate(twin, Eigen::Vector3d(3.0, -4.0, 1.0), e.u, 60);
  const Eigen::VectorXd x0 = InitialState(twin, e);
  EXPECT_LT((Simulate(twin, x0, e.u, 60) - e.y).norm(), 1e-8 * e.y.norm());
  const Eigen::Vector3d unseen = Eigen::Vector3d(2.0, -1.0, 0.0).normalized();
  EXPECT_LT(std::abs(unseen.dot(x0)), 1e-8) << x0.transpose();
  EXPECT_NEAR(x0[0] + 2.0 * x0[1], 3.0 - 8.0, 1e-8);
  EXPECT_NEAR(x0[2], 1.0, 1e-8);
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
