// Fixture factories shared by the identification tests.
#ifndef STRIDE_TESTS_IDENT_TEST_SYSTEMS_H_
#define STRIDE_TESTS_IDENT_TEST_SYSTEMS_H_

#include <Eigen/Core>
#include <Eigen/Eigenvalues>
#include <algorithm>
#include <complex>
#include <random>
#include <vector>

#include "stride/engine/state_space_model.h"
#include "stride/ident/po_moesp.h"

namespace stride::testing {

// A random stable system in real modal form with poles of modulus in [0.5, 0.95].
inline StateSpaceModel RandomStableSystem(int n, int m, int p, unsigned seed) {
  std::mt19937 rng(seed);
  std::uniform_real_distribution<double> mod(0.5, 0.95), ang(0.1, 2.5), coef(-1.0, 1.0);
  StateSpaceModel s;
  Eigen::MatrixXd modal = Eigen::MatrixXd::Zero(n, n);
  for (int i = 0; i < n; i += 2) {
    const double r = mod(rng), a = ang(rng);
    if (i + 1 < n) {
      modal.block<2, 2>(i, i) << r * std::cos(a), r * std::sin(a), -r * std::sin(a),
          r * std::cos(a);
    } else {
      modal(i, i) = r;
    }
  }
  Eigen::MatrixXd t(n, n);
  for (int i = 0; i < n; ++i)
    for (int j = 0; j < n; ++j) t(i, j) = coef(rng) + (i == j ? 2.0 : 0.0);
  s.A = t * modal * t.inverse();
  s.B.resize(n, m);
  s.C.resize(p, n);
  s.D.resize(p, m);
  for (int i = 0; i < n; ++i)
    for (int j = 0; j < m; ++j) s.B(i, j) = coef(rng);
  for (int i = 0; i < p; ++i)
    for (int j = 0; j < n; ++j) s.C(i, j) = coef(rng);
  for (int i = 0; i < p; ++i)
    for (int j = 0; j < m; ++j) s.D(i, j) = 0.3 * coef(rng);
  return s;
}

// Experiments of `system` driven by white noise, each from its own random initial state, with
// output noise of standard deviation `noise`.
inline std::vector<Experiment> SimulatedExperiments(const StateSpaceModel& system, int count,
                                                    int samples, double noise, unsigned seed) {
  std::mt19937 rng(seed);
  std::normal_distribution<double> g(0.0, 1.0);
  std::vector<Experiment> out;
  for (int k = 0; k < count; ++k) {
    Experiment e;
    e.u.resize(samples, system.inputs());
    for (int i = 0; i < e.u.size(); ++i) e.u.data()[i] = g(rng);
    Eigen::VectorXd x0(system.order());
    for (int i = 0; i < x0.size(); ++i) x0[i] = 2.0 * g(rng);
    e.y = Simulate(system, x0, e.u, samples);
    for (int i = 0; i < e.y.size(); ++i) e.y.data()[i] += noise * g(rng);
    out.push_back(std::move(e));
  }
  return out;
}

// Eigenvalues sorted by (real, imag) for comparison.
inline std::vector<std::complex<double>> SortedEigenvalues(const Eigen::MatrixXd& a) {
  Eigen::EigenSolver<Eigen::MatrixXd> es(a, false);
  std::vector<std::complex<double>> v(es.eigenvalues().data(), es.eigenvalues().data() + a.rows());
  std::sort(v.begin(), v.end(), [](auto x, auto y) {
    return x.real() != y.real() ? x.real() < y.real() : x.imag() < y.imag();
  });
  return v;
}
}  // namespace stride::testing

#endif  // STRIDE_TESTS_IDENT_TEST_SYSTEMS_H_
