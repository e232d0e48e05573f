// B and D by least squares from lagged moments of the data. For a model whose impulse response
// dies out within `lags` steps (driven models with every pole inside a radius below 1), the normal
// equations of BdLeastSquares need the data only through sums of lagged products of the inputs
// and outputs, which do not depend on the model: they are formed once per subsystem, and each
// order change then costs a few milliseconds instead of a pass over every sample (the viewer's
// order sliders).
#ifndef STRIDE_IDENT_BD_MOMENTS_H_
#define STRIDE_IDENT_BD_MOMENTS_H_

#include <Eigen/Core>
#include <functional>
#include <vector>

#include "stride/ident/po_moesp.h"

namespace stride {

// Enough for every pole within 0.9 (132 lags to 1e-6).
inline constexpr int kMaxBdLags = 140;

struct BdMoments {
  int lags = 0, m = 0, p = 0;
  // Sums over experiments and t of u(t-1-k) u(t-1-l)^T, R(k, l), for k, l in [-1, lags - 1]
  // (k = -1 is u(t) itself; samples before an experiment's start are 0), m x m, in two parts.
  // The first row, ruu_first[l + 1] = R(-1, l) (the first column is its transpose).
  std::vector<Eigen::MatrixXd> ruu_first;
  // ryu[k + 1] = sum of y(t) u(t-1-k)^T, p x m.
  std::vector<Eigen::MatrixXd> ryu;
  // The experiments' last `lags` inputs, latest first: row e, columns j m .. j m + m - 1 hold
  // u(T - 1 - j) (zero before the experiment's start). With the first row they give every R(k, l):
  // R(k, l) = R(k-1, l-1) - (the sum over experiments of u(T-1-k) u(T-1-l)^T).
  Eigen::MatrixXd ends;
  // The first `lags` samples of each experiment (the initial-state terms).
  std::vector<Experiment> heads;
  // Sign twins among the heads (a training clip and its mirror): twin_of[f] = e < f when head f's
  // inputs are head e's with each input's sign flipped or kept, the same flips (twin_signs, +1 or
  // -1 per input) for every twin; -1 for a head without one. An experiment is at most one
  // other's twin. Their initial-state terms differ only in those signs, which halves and splits
  // the elimination of the initial states (BdLeastSquaresFromMoments). Empty: no twins.
  std::vector<int> twin_of;
  Eigen::VectorXd twin_signs;
  bool empty() const { return lags == 0; }
};

// The lags after which radius^lags <= 1e-6, or 0 when that is more than kMaxBdLags (or radius
// is not in (0, 1)): then the exact pass (BdLeastSquares) is the one to use.
int BdLags(double radius);

// The moments of `experiments` for `lags` lags. Throws std::invalid_argument on experiments of
// different sizes or lags outside [1, kMaxBdLags].
BdMoments BdMomentsOf(const std::vector<Experiment>& experiments, int lags);

// B and D (one free initial state per experiment) from the moments: BdLeastSquares' normal
// equations with the impulse response cut after `lags` steps (A's spectral radius must be within
// the radius the lags were chosen for), with the same ridge as BdLeastSquares. Fastest for A in
// the real modal form Stabilise leaves (1 x 1 and 2 x 2 rotation-scaling blocks on the
// diagonal); any other A takes a slower way to the same equations. Throws
// std::invalid_argument on sizes that do not match.
// `progress`, when given, hears the fraction done (0..1): at a large order this takes seconds.
void BdLeastSquaresFromMoments(const BdMoments& moments, const Eigen::Ref<const Eigen::MatrixXd>& A,
                               const Eigen::Ref<const Eigen::MatrixXd>& C, Eigen::MatrixXd* B,
                               Eigen::MatrixXd* D, double relative_ridge = 1e-14,
                               const std::function<void(double)>& progress = nullptr);

}  // namespace stride

#endif  // STRIDE_IDENT_BD_MOMENTS_H_
