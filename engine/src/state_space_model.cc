#include "stride/engine/state_space_model.h"

#include <Eigen/Eigenvalues>
#include <stdexcept>
#include <string>

namespace stride {

bool StateSpaceModel::Validate() const {
  const auto n = A.rows();
  return A.cols() == n && B.rows() == n && C.cols() == n && D.rows() == C.rows() &&
         D.cols() == B.cols();
}

void SimState::Reset(const StateSpaceModel& model) {
  x = Eigen::VectorXd::Zero(model.order());
  scratch = Eigen::VectorXd::Zero(model.order());
}

bool Step(const StateSpaceModel& model, SimState* state, const Eigen::Ref<const Eigen::VectorXd>& u,
          Eigen::Ref<Eigen::VectorXd> y) {
  if (state->x.size() != model.order() || state->scratch.size() != model.order() ||
      u.size() != model.inputs() || y.size() != model.outputs()) {
    return false;
  }
  // Output first (it uses the current state), then the state update into the scratch buffer.
  y.noalias() = model.C * state->x;
  if (model.inputs() > 0) y.noalias() += model.D * u;
  state->scratch.noalias() = model.A * state->x;
  if (model.inputs() > 0) state->scratch.noalias() += model.B * u;
  state->x.swap(state->scratch);
  // Blow-up check: reset rather than propagate NaN/inf.
  if (!state->x.allFinite()) {
    state->x.setZero();
    return false;
  }
  return true;
}

Eigen::MatrixXd SimulateStates(const StateSpaceModel& model,
                               const Eigen::Ref<const Eigen::VectorXd>& x0,
                               const Eigen::Ref<const Eigen::MatrixXd>& u, int steps,
                               Eigen::MatrixXd* y) {
  if (!model.Validate() || x0.size() != model.order() || steps < 0 ||
      (model.inputs() > 0 && (u.cols() != model.inputs() || u.rows() < steps))) {
    throw std::invalid_argument("Simulate: expected x0 of size " + std::to_string(model.order()) +
                                " and inputs " + std::to_string(steps) + " x " +
                                std::to_string(model.inputs()) + ", got " +
                                std::to_string(x0.size()) + " and " + std::to_string(u.rows()) +
                                " x " + std::to_string(u.cols()));
  }
  const bool driven = model.inputs() > 0;
  Eigen::MatrixXd x(model.order(), steps);
  if (steps > 0) {
    // x(t + 1) = A x(t) + B u(t): the input terms first, for every sample at once.
    if (driven) {
      x.rightCols(steps - 1).noalias() = model.B * u.topRows(steps - 1).transpose();
    } else {
      x.rightCols(steps - 1).setZero();
    }
    x.col(0) = x0;
    for (int t = 1; t < steps; ++t) x.col(t).noalias() += model.A * x.col(t - 1);
  }
  if (y != nullptr) {
    y->resize(steps, model.outputs());
    y->noalias() = x.transpose() * model.C.transpose();
    if (driven) y->noalias() += u.topRows(steps) * model.D.transpose();
  }
  return x;
}

Eigen::MatrixXd Simulate(const StateSpaceModel& model, const Eigen::Ref<const Eigen::VectorXd>& x0,
                         const Eigen::Ref<const Eigen::MatrixXd>& u, int steps) {
  Eigen::MatrixXd y;
  SimulateStates(model, x0, u, steps, &y);
  return y;
}

double SpectralRadius(const Eigen::Ref<const Eigen::MatrixXd>& A) {
  if (A.rows() == 0) return 0.0;
  Eigen::EigenSolver<Eigen::MatrixXd> es(A, false);
  return es.eigenvalues().cwiseAbs().maxCoeff();
}

}  // namespace stride
