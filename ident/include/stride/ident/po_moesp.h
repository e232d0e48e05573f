// Multi-experiment PO-MOESP (Verhaegen 1994; Suleiman 2006 eq. 13): the block-Hankel matrices of
// every experiment are placed side by side and one LQ factorisation serves them all; experiments
// are never concatenated in time. The factorisation (and the SVD it feeds) is computed once per
// (data, alpha) and reused for every order n.
#ifndef STRIDE_IDENT_PO_MOESP_H_
#define STRIDE_IDENT_PO_MOESP_H_

#include <Eigen/Core>
#include <vector>

#include "stride/engine/state_space_model.h"

namespace stride {

// One experiment: inputs u (T x m, rows are samples; m may be 0) and outputs y (T x p).
struct Experiment {
  Eigen::MatrixXd u, y;
};

// What identification keeps of the data: the lower-triangular factor L of the stacked Hankel
// matrix [Uf; Up; Yp; Yf] (2*alpha*(m+p) rows), the SVD of [R42 R43] and L31 * inv(L11).
struct MoespFactorisation {
  int m = 0, p = 0, alpha = 0;
  long columns = 0;   // Hankel columns over all experiments
  Eigen::MatrixXd L;  // lower triangular, L * L^T = H * H^T / columns
  Eigen::MatrixXd U;  // left singular vectors of [R42 R43], alpha*p x alpha*p
  Eigen::VectorXd singular_values;
  Eigen::MatrixXd K;  // R41 * inv(R11): alpha*p x alpha*m (eq. 9 needs only this)
  // Largest order the factorisation allows (alpha*p - 1, and below alpha*(m+p) columns of R4x).
  int MaxOrder() const;
};

// Builds the factorisation from experiments sharing m and p. The Gram matrix H*H^T is accumulated
// from lagged products (O(T * alpha * (m+p)^2)), then factored by Cholesky with a tiny relative
// ridge (1e-14 of each diagonal, raised until the factor exists), the compression SLICOT's IB01AD
// calls ALG = C. Throws std::invalid_argument on inconsistent sizes, alpha < 2 or too little data.
MoespFactorisation Factorise(const std::vector<Experiment>& experiments, int alpha);

// A and C of order n by shift invariance of the extended observability matrix
// Gamma = U_n S_n^(1/2); B and D by the paper's eq. 9 (orthogonal complement U_n^perp) when
// with_bd. Throws std::invalid_argument if n is outside [1, MaxOrder()].
StateSpaceModel ModelFromFactorisation(const MoespFactorisation& f, int n, bool with_bd = true);

// B and D by least squares once A and C are known, with one free initial state per experiment.
// x0 (optional) receives those initial states. relative_ridge times the mean diagonal of the
// normal equations is added to it (Tikhonov): periodic inputs leave directions the data cannot
// tell apart, and the ridge keeps the solution there small instead of hanging on rounding.
// Throws std::invalid_argument on size mismatch.
void BdLeastSquares(const std::vector<Experiment>& experiments,
                    const Eigen::Ref<const Eigen::MatrixXd>& A,
                    const Eigen::Ref<const Eigen::MatrixXd>& C, Eigen::MatrixXd* B,
                    Eigen::MatrixXd* D, std::vector<Eigen::VectorXd>* x0 = nullptr,
                    double relative_ridge = 1e-14);

// Least-squares initial state of one experiment for a known model; least norm in the directions
// the experiment does not see (an unobservable mode).
Eigen::VectorXd InitialState(const StateSpaceModel& model, const Experiment& e);

// The same for every experiment, sharing the work that depends on the model and a length only.
std::vector<Eigen::VectorXd> InitialStates(const StateSpaceModel& model,
                                           const std::vector<Experiment>& experiments);

// Simulation fit per output, percent: 100 * (1 - |y - yhat| / |y - mean(y)|).
Eigen::VectorXd FitPercent(const Eigen::Ref<const Eigen::MatrixXd>& y,
                           const Eigen::Ref<const Eigen::MatrixXd>& yhat);

// Order at the largest gap of the log singular values among the first `max_order`.
int SuggestedOrder(const Eigen::Ref<const Eigen::VectorXd>& s, int max_order);

// Moves every eigenvalue of A with modulus above `radius` onto that radius, keeping its angle;
// transforms the model to real modal form (B, C change basis accordingly). Returns the spectral
// radius before. For an autonomous oscillator, `sustain_angles` lists the gait harmonics (radians
// per sample): the pole pair closest to each (within a quarter of the first) is put exactly on the
// unit circle at that angle, so the oscillation neither dies out nor grows nor drifts in phase.
double Stabilise(StateSpaceModel* model, double radius,
                 const std::vector<double>& sustain_angles = {});

}  // namespace stride

#endif  // STRIDE_IDENT_PO_MOESP_H_
