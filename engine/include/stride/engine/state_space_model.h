// Discrete linear state-space models x[t+1] = A x[t] + B u[t], y[t] = C x[t] + D u[t], and their
// allocation-free stepping. The model is immutable; the state is a preallocated workspace.
#ifndef STRIDE_ENGINE_STATE_SPACE_MODEL_H_
#define STRIDE_ENGINE_STATE_SPACE_MODEL_H_

#include <Eigen/Core>

namespace stride {

// A, B, C, D: n x n, n x m, p x n, p x m. m may be 0 (an autonomous model).
struct StateSpaceModel {
  Eigen::MatrixXd A, B, C, D;

  int order() const { return static_cast<int>(A.rows()); }
  int inputs() const { return static_cast<int>(B.cols()); }
  int outputs() const { return static_cast<int>(C.rows()); }
  // True when the four matrices have consistent sizes.
  bool Validate() const;
};

// Mutable state of one model: x and a scratch vector of the same size.
struct SimState {
  Eigen::VectorXd x, scratch;
  // Sizes the state for `model` and sets it to zero.
  void Reset(const StateSpaceModel& model);
};

// One step: writes y = C x + D u, then advances x to A x + B u. Returns false (and leaves the
// state untouched) when sizes disagree; returns false and zeroes the state when it is no longer
// finite (numerical blow-up). Never allocates.
bool Step(const StateSpaceModel& model, SimState* state, const Eigen::Ref<const Eigen::VectorXd>& u,
          Eigen::Ref<Eigen::VectorXd> y);

// Free simulation from x0: u is T x m (rows are samples), returns T x p. Throws
// std::invalid_argument on size mismatch.
Eigen::MatrixXd Simulate(const StateSpaceModel& model, const Eigen::Ref<const Eigen::VectorXd>& x0,
                         const Eigen::Ref<const Eigen::MatrixXd>& u, int steps);

// The same simulation's states, n x steps (column t is the state the output at sample t is read
// from), and, when `y` is given, its outputs (steps x p). The inputs go through B and D for every
// sample as one product; only the state recursion is sample by sample. Throws
// std::invalid_argument on size mismatch.
Eigen::MatrixXd SimulateStates(const StateSpaceModel& model,
                               const Eigen::Ref<const Eigen::VectorXd>& x0,
                               const Eigen::Ref<const Eigen::MatrixXd>& u, int steps,
                               Eigen::MatrixXd* y = nullptr);

// Largest eigenvalue modulus of A (0 for an empty model).
double SpectralRadius(const Eigen::Ref<const Eigen::MatrixXd>& A);

}  // namespace stride

#endif  // STRIDE_ENGINE_STATE_SPACE_MODEL_H_
