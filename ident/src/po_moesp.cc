#include "stride/ident/po_moesp.h"

#include <cassert>
#include <Eigen/Cholesky>
#include <Eigen/Eigenvalues>
#include <Eigen/QR>
#include <Eigen/SVD>
#include <algorithm>
#include <cmath>
#include <complex>
#include <map>
#include <stdexcept>
#include <string>

namespace stride {

namespace {

std::string Dims(Eigen::Index r, Eigen::Index c) {
  return std::to_string(r) + " x " + std::to_string(c);
}

}  // namespace

int MoespFactorisation::MaxOrder() const {
  return std::max(0, std::min(alpha * p - 1, alpha * (m + p)));
}

MoespFactorisation Factorise(const std::vector<Experiment>& experiments, int alpha) {
  if (experiments.empty()) throw std::invalid_argument("Factorise: no experiments");
  if (alpha < 2)
    throw std::invalid_argument("Factorise: alpha must be at least 2, got " +
                                std::to_string(alpha));
  const int m = static_cast<int>(experiments[0].u.cols());
  const int p = static_cast<int>(experiments[0].y.cols());
  if (p < 1) throw std::invalid_argument("Factorise: experiments need at least one output");
  const int d = m + p, rows = 2 * alpha * d;
  // Gram matrix of the Hankel rows in natural order (lag-major), accumulated over experiments.
  Eigen::MatrixXd gram = Eigen::MatrixXd::Zero(rows, rows);
  long columns = 0;
  for (size_t e = 0; e < experiments.size(); ++e) {
    const Experiment& x = experiments[e];
    if (x.u.cols() != m || x.y.cols() != p || (m > 0 && x.u.rows() != x.y.rows())) {
      throw std::invalid_argument(
          "Factorise: experiment " + std::to_string(e) + " has u " + Dims(x.u.rows(), x.u.cols()) +
          " and y " + Dims(x.y.rows(), x.y.cols()) + ", expected " + std::to_string(m) +
          " inputs and " + std::to_string(p) + " outputs on the same samples");
    }
    const long t_count = x.y.rows();
    const long nc = t_count - 2 * alpha + 1;
    if (nc < 1) continue;  // too short for this alpha: contributes no column
    columns += nc;
    Eigen::MatrixXd z(t_count, d);
    if (m > 0) z.leftCols(m) = x.u;
    z.rightCols(p) = x.y;
    // First block row directly, then the rest by the Hankel shift recursion.
    std::vector<Eigen::MatrixXd> blocks(2 * alpha);
    for (int l = 0; l < 2 * alpha; ++l) blocks[l] = z.topRows(nc).transpose() * z.middleRows(l, nc);
    for (int delta = 0; delta < 2 * alpha; ++delta) {
      Eigen::MatrixXd g = blocks[delta];
      for (int i = 0; i + delta < 2 * alpha; ++i) {
        if (i > 0) {
          g.noalias() -= z.row(i - 1).transpose() * z.row(i - 1 + delta);
          g.noalias() += z.row(nc + i - 1).transpose() * z.row(nc + i - 1 + delta);
        }
        gram.block(i * d, (i + delta) * d, d, d) += g;
        if (delta > 0) gram.block((i + delta) * d, i * d, d, d) += g.transpose();
      }
    }
  }
  if (columns < rows) {
    throw std::invalid_argument("Factorise: " + std::to_string(columns) +
                                " Hankel columns over all experiments, need at least " +
                                std::to_string(rows) + " for alpha = " + std::to_string(alpha) +
                                " (lower alpha or add data)");
  }
  gram /= static_cast<double>(columns);
  // Row order of the paper: [Uf; Up; Yp; Yf] (future = lags alpha..2 alpha-1).
  std::vector<int> perm;
  perm.reserve(rows);
  for (int i = alpha; i < 2 * alpha; ++i)
    for (int a = 0; a < m; ++a) perm.push_back(i * d + a);
  for (int i = 0; i < alpha; ++i)
    for (int a = 0; a < m; ++a) perm.push_back(i * d + a);
  for (int i = 0; i < alpha; ++i)
    for (int a = 0; a < p; ++a) perm.push_back(i * d + m + a);
  for (int i = alpha; i < 2 * alpha; ++i)
    for (int a = 0; a < p; ++a) perm.push_back(i * d + m + a);
  Eigen::MatrixXd g(rows, rows);
  for (int r = 0; r < rows; ++r)
    for (int c = 0; c < rows; ++c) g(r, c) = gram(perm[r], perm[c]);
  // Cholesky of the Gram matrix = the L of the LQ factorisation (up to signs); a tiny ridge keeps
  // it defined for exactly periodic or constant inputs.
  const double mean_diag = std::max(g.diagonal().mean(), 1e-300);
  Eigen::LLT<Eigen::MatrixXd> llt;
  for (double ridge = 1e-14;; ridge *= 100.0) {
    Eigen::MatrixXd gr = g;
    gr.diagonal().array() += ridge * (g.diagonal().array() + mean_diag);
    llt.compute(gr);
    if (llt.info() == Eigen::Success) break;
    if (ridge > 1e-2)
      throw std::invalid_argument("Factorise: the data's Gram matrix is not positive definite");
  }
  MoespFactorisation f;
  f.m = m;
  f.p = p;
  f.alpha = alpha;
  f.columns = columns;
  f.L = llt.matrixL();
  const int am = alpha * m, ap = alpha * p;
  const Eigen::MatrixXd r4 = f.L.block(2 * am + ap, am, ap, am + ap);  // [R42 R43]
  Eigen::BDCSVD<Eigen::MatrixXd> svd(r4, Eigen::ComputeFullU);
  f.U = svd.matrixU();
  f.singular_values = svd.singularValues();
  if (f.singular_values.size() < ap) {
    f.singular_values.conservativeResize(ap);
    f.singular_values.tail(ap - svd.singularValues().size()).setZero();
  }
  if (m > 0) {
    const Eigen::MatrixXd l11 = f.L.topLeftCorner(am, am);
    const Eigen::MatrixXd l41 = f.L.block(2 * am + ap, 0, ap, am);
    // K = L41 * inv(L11), via a triangular solve on the transposes.
    f.K = l11.transpose().triangularView<Eigen::Upper>().solve(l41.transpose()).transpose();
  }
  return f;
}

StateSpaceModel ModelFromFactorisation(const MoespFactorisation& f, int n, bool with_bd) {
  if (n < 1 || n > f.MaxOrder()) {
    throw std::invalid_argument("ModelFromFactorisation: order " + std::to_string(n) +
                                " is outside [1, " + std::to_string(f.MaxOrder()) +
                                "] for alpha = " + std::to_string(f.alpha));
  }
  const int p = f.p, m = f.m, alpha = f.alpha, ap = alpha * p;
  assert(f.U.rows() == ap && f.singular_values.size() >= n && "factorisation of other sizes");
  // Extended observability matrix from the n dominant singular directions.
  const Eigen::MatrixXd gamma =
      f.U.leftCols(n) * f.singular_values.head(n).cwiseMax(1e-300).cwiseSqrt().asDiagonal();
  StateSpaceModel model;
  model.C = gamma.topRows(p);
  model.A = gamma.topRows(ap - p).colPivHouseholderQr().solve(gamma.bottomRows(ap - p));
  model.B = Eigen::MatrixXd::Zero(n, m);
  model.D = Eigen::MatrixXd::Zero(p, m);
  if (m == 0 || !with_bd) return model;
  // Eq. 9: U_perp^T R41 R11^-1 = U_perp^T T(B, D), linear in [D; B], solved block column by
  // block column of the Toeplitz matrix T.
  const int q = ap - n;
  const Eigen::MatrixXd xi = f.U.rightCols(q).transpose();
  const Eigen::MatrixXd rhs_all = xi * f.K;
  Eigen::MatrixXd lhs(alpha * q, p + n), rhs(alpha * q, m);
  for (int j = 0; j < alpha; ++j) {
    lhs.block(j * q, 0, q, p) = xi.middleCols(j * p, p);
    const int rest = (alpha - 1 - j) * p;
    if (rest > 0) {
      lhs.block(j * q, p, q, n).noalias() = xi.middleCols((j + 1) * p, rest) * gamma.topRows(rest);
    } else {
      lhs.block(j * q, p, q, n).setZero();
    }
    rhs.middleRows(j * q, q) = rhs_all.middleCols(j * m, m);
  }
  const Eigen::MatrixXd db = lhs.colPivHouseholderQr().solve(rhs);
  model.D = db.topRows(p);
  model.B = db.bottomRows(n);
  return model;
}

void BdLeastSquares(const std::vector<Experiment>& experiments,
                    const Eigen::Ref<const Eigen::MatrixXd>& A,
                    const Eigen::Ref<const Eigen::MatrixXd>& C, Eigen::MatrixXd* B,
                    Eigen::MatrixXd* D, std::vector<Eigen::VectorXd>* x0, double relative_ridge) {
  const int n = static_cast<int>(A.rows());
  const int p = static_cast<int>(C.rows());
  if (experiments.empty() || A.cols() != n || C.cols() != n) {
    throw std::invalid_argument("BdLeastSquares: expected square A and C with " +
                                std::to_string(n) + " columns");
  }
  const int m = static_cast<int>(experiments[0].u.cols());
  const int nb = n * m, nd = p * m, shared = nb + nd;
  const int k_count = static_cast<int>(experiments.size());
  const int q = shared + k_count * n;
  Eigen::MatrixXd normal = Eigen::MatrixXd::Zero(q, q);
  Eigen::VectorXd rhs = Eigen::VectorXd::Zero(q);
  for (int k = 0; k < k_count; ++k) {
    const Experiment& e = experiments[k];
    if (e.u.cols() != m || e.y.cols() != p || e.u.rows() != e.y.rows()) {
      throw std::invalid_argument("BdLeastSquares: experiment " + std::to_string(k) + " has u " +
                                  Dims(e.u.rows(), e.u.cols()) + " and y " +
                                  Dims(e.y.rows(), e.y.cols()));
    }
    const int t_count = static_cast<int>(e.y.rows());
    // Regressor of this experiment, per sample: [d y / d vec(B), d y / d vec(D), C A^t]. The D
    // columns are u_t^T (x) I_p: their products are formed in closed form, and only the dense
    // B and x0 columns go through the rank update (several times faster for wide chains).
    const int nbx = nb + n;
    Eigen::MatrixXd phi = Eigen::MatrixXd::Zero(t_count * p, nbx);
    Eigen::MatrixXd xb = Eigen::MatrixXd::Zero(n, nb), xb_next(n, nb);
    Eigen::MatrixXd obs = C;                                  // C A^t
    Eigen::MatrixXd g_bx_d = Eigen::MatrixXd::Zero(nbx, nd);  // [B x0]^T (u^T (x) I_p)
    Eigen::MatrixXd uu = Eigen::MatrixXd::Zero(m, m);
    Eigen::VectorXd r_d = Eigen::VectorXd::Zero(nd);
    for (int t = 0; t < t_count; ++t) {
      phi.block(t * p, 0, p, nb).noalias() = C * xb;
      phi.block(t * p, nb, p, n) = obs;
      const auto rows = phi.middleRows(t * p, p);
      for (int a = 0; a < m; ++a) {
        const double ua = e.u(t, a);
        g_bx_d.middleCols(a * p, p).noalias() += ua * rows.transpose();
        r_d.segment(a * p, p) += ua * e.y.row(t).transpose();
      }
      uu.noalias() += e.u.row(t).transpose() * e.u.row(t);
      // Advance the state sensitivities: X_B(t+1) = A X_B(t) + u_t^T (x) I_n.
      xb_next.noalias() = A * xb;
      for (int a = 0; a < m; ++a) xb_next.block(0, a * n, n, n).diagonal().array() += e.u(t, a);
      xb.swap(xb_next);
      obs = obs * A;
    }
    const Eigen::VectorXd y_vec = Eigen::MatrixXd(e.y.transpose()).reshaped();
    Eigen::MatrixXd g_bx(nbx, nbx);
    g_bx.setZero();
    g_bx.selfadjointView<Eigen::Lower>().rankUpdate(phi.transpose());
    g_bx = g_bx.selfadjointView<Eigen::Lower>();
    const Eigen::VectorXd r_bx = phi.transpose() * y_vec;
    // Assemble in the order [B, D, x0].
    Eigen::MatrixXd g(shared + n, shared + n);
    g.topLeftCorner(nb, nb) = g_bx.topLeftCorner(nb, nb);
    g.block(0, shared, nb, n) = g_bx.topRightCorner(nb, n);
    g.block(shared, 0, n, nb) = g_bx.bottomLeftCorner(n, nb);
    g.bottomRightCorner(n, n) = g_bx.bottomRightCorner(n, n);
    g.block(0, nb, nb, nd) = g_bx_d.topRows(nb);
    g.block(shared, nb, n, nd) = g_bx_d.bottomRows(n);
    g.block(nb, 0, nd, nb) = g_bx_d.topRows(nb).transpose();
    g.block(nb, shared, nd, n) = g_bx_d.bottomRows(n).transpose();
    g.block(nb, nb, nd, nd).setZero();
    for (int a = 0; a < m; ++a)
      for (int b = 0; b < m; ++b)
        g.block(nb + a * p, nb + b * p, p, p).diagonal().setConstant(uu(a, b));
    Eigen::VectorXd r(shared + n);
    r.head(nb) = r_bx.head(nb);
    r.segment(nb, nd) = r_d;
    r.tail(n) = r_bx.tail(n);
    // Scatter into the shared block and this experiment's x0 block.
    const int xo = shared + k * n;
    normal.topLeftCorner(shared, shared) += g.topLeftCorner(shared, shared);
    normal.block(0, xo, shared, n) += g.topRightCorner(shared, n);
    normal.block(xo, 0, n, shared) += g.bottomLeftCorner(n, shared);
    normal.block(xo, xo, n, n) += g.bottomRightCorner(n, n);
    rhs.head(shared) += r.head(shared);
    rhs.segment(xo, n) += r.tail(n);
  }
  const double ridge = relative_ridge * std::max(normal.diagonal().mean(), 1e-300);
  normal.diagonal().array() += ridge;
  const Eigen::VectorXd theta = normal.ldlt().solve(rhs);
  *B = Eigen::Map<const Eigen::MatrixXd>(theta.data(), n, m);
  *D = Eigen::Map<const Eigen::MatrixXd>(theta.data() + nb, p, m);
  if (x0 != nullptr) {
    x0->clear();
    for (int k = 0; k < k_count; ++k) x0->push_back(theta.segment(shared + k * n, n));
  }
}

namespace {

// Least-squares initial states for one model over experiments of several lengths: the
// observability matrix [C; C A; ...] is built once for the longest, the normal matrix and its
// eigen-decomposition once per length. (A QR per trial, 1068 x 8 each, was two thirds of the
// warm-up priors' pass of an order change: 2 of 3 ms for the left leg on a plain x86-64 build.)
class InitialStateSolver {
 public:
  InitialStateSolver(const StateSpaceModel& model, int max_length)
      : model_(model), obs_(static_cast<Eigen::Index>(std::max(max_length, 0)) * model.outputs(),
                            model.order()) {
    const int p = model.outputs();
    if (max_length > 0) obs_.topRows(p) = model.C;
    for (int t = 1; t < max_length; ++t)
      obs_.middleRows(t * p, p).noalias() = obs_.middleRows((t - 1) * p, p) * model.A;
  }

  // min over x0 of sum_t |y(t) - forced(t) - C A^t x0|^2, least norm where the data do not see a
  // direction (an unobservable or unexcited mode): the eigen-directions of the normal matrix
  // under 1e-12 of its largest (singular values of the observability matrix under 1e-6 of its
  // largest) are left at zero. (A QR's basic solution gave such a direction of the pelvis model a
  // state of 1e9 and the warm-up's state prior a variance of 4.5e19.)
  Eigen::VectorXd Solve(const Experiment& e) {
    const int n = model_.order(), p = model_.outputs();
    const int t_count = static_cast<int>(e.y.rows());
    if (n == 0) return Eigen::VectorXd();
    Eigen::MatrixXd forced;
    SimulateStates(model_, Eigen::VectorXd::Zero(n), e.u, t_count, &forced);
    const Eigen::MatrixXd resid = (e.y - forced).transpose();  // p x T: column t is sample t
    const auto obs = obs_.topRows(static_cast<Eigen::Index>(t_count) * p);
    auto found = normal_.find(t_count);
    if (found == normal_.end()) {
      Eigen::MatrixXd normal = Eigen::MatrixXd::Zero(n, n);
      normal.selfadjointView<Eigen::Lower>().rankUpdate(obs.transpose());
      found =
          normal_.emplace(t_count, Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd>(normal)).first;
    }
    const Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd>& es = found->second;
    const Eigen::VectorXd& lambda = es.eigenvalues();
    const double floor = 1e-12 * std::max(lambda.maxCoeff(), 0.0);
    Eigen::VectorXd coeff = es.eigenvectors().transpose() * (obs.transpose() * resid.reshaped());
    for (int i = 0; i < n; ++i)
      coeff[i] = lambda[i] > floor ? coeff[i] / lambda[i] : 0.0;
    return es.eigenvectors() * coeff;
  }

 private:
  const StateSpaceModel& model_;
  Eigen::MatrixXd obs_;
  std::map<int, Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd>> normal_;
};

}  // namespace

Eigen::VectorXd InitialState(const StateSpaceModel& model, const Experiment& e) {
  return InitialStateSolver(model, static_cast<int>(e.y.rows())).Solve(e);
}

std::vector<Eigen::VectorXd> InitialStates(const StateSpaceModel& model,
                                           const std::vector<Experiment>& experiments) {
  int longest = 0;
  for (const Experiment& e : experiments) longest = std::max<int>(longest, e.y.rows());
  InitialStateSolver solver(model, longest);
  std::vector<Eigen::VectorXd> x0;
  x0.reserve(experiments.size());
  for (const Experiment& e : experiments) x0.push_back(solver.Solve(e));
  return x0;
}

Eigen::VectorXd FitPercent(const Eigen::Ref<const Eigen::MatrixXd>& y,
                           const Eigen::Ref<const Eigen::MatrixXd>& yhat) {
  Eigen::VectorXd fit(y.cols());
  for (Eigen::Index c = 0; c < y.cols(); ++c) {
    const double den = (y.col(c).array() - y.col(c).mean()).matrix().norm();
    fit[c] = den > 0 ? 100.0 * (1.0 - (y.col(c) - yhat.col(c)).norm() / den) : 0.0;
  }
  return fit;
}

int SuggestedOrder(const Eigen::Ref<const Eigen::VectorXd>& s, int max_order) {
  int best = 1;
  double best_gap = -1.0;
  const int top = std::min<int>(max_order, static_cast<int>(s.size()) - 1);
  for (int i = 2; i <= top; ++i) {
    const double gap = std::log(std::max(s[i - 1], 1e-300)) - std::log(std::max(s[i], 1e-300));
    if (gap > best_gap) {
      best_gap = gap;
      best = i;
    }
  }
  return best;
}

double Stabilise(StateSpaceModel* model, double radius, const std::vector<double>& sustain_angles) {
  const int n = model->order();
  if (n == 0) return 0.0;
  Eigen::EigenSolver<Eigen::MatrixXd> es(model->A);
  const Eigen::VectorXcd lambda = es.eigenvalues();
  const Eigen::MatrixXcd v = es.eigenvectors();
  const double before = lambda.cwiseAbs().maxCoeff();
  // Real modal basis: a column per real pole, two (Re, Im) per complex pair.
  Eigen::MatrixXd t(n, n);
  Eigen::MatrixXd modal = Eigen::MatrixXd::Zero(n, n);
  std::vector<int> pair_start;
  int col = 0;
  for (int i = 0; i < n && col < n; ++i) {
    const std::complex<double> l = lambda[i];
    if (std::abs(l.imag()) < 1e-12) {
      t.col(col) = v.col(i).real();
      modal(col, col) = l.real();
      ++col;
    } else if (l.imag() > 0.0 && col + 1 < n) {
      t.col(col) = v.col(i).real();
      t.col(col + 1) = v.col(i).imag();
      modal.block<2, 2>(col, col) << l.real(), l.imag(), -l.imag(), l.real();
      pair_start.push_back(col);
      col += 2;
    }
  }
  Eigen::JacobiSVD<Eigen::MatrixXd> tsvd(t);
  const double cond = tsvd.singularValues()(0) / std::max(tsvd.singularValues()(n - 1), 1e-300);
  if (col != n || cond > 1e10 || !t.allFinite()) {
    // Defective or ill-conditioned basis: scale the whole matrix instead.
    if (before > radius) model->A *= radius / before;
    return before;
  }
  // Sustained gait harmonics: the pair closest to each target angle goes onto the unit circle.
  std::vector<bool> sustained(n, false);
  for (double target : sustain_angles) {
    int best = -1;
    double best_d = 0.25 * sustain_angles[0];
    for (int c : pair_start) {
      if (sustained[c]) continue;
      const double angle = std::atan2(modal(c, c + 1), modal(c, c));
      if (std::abs(angle - target) < best_d) {
        best_d = std::abs(angle - target);
        best = c;
      }
    }
    if (best >= 0) {
      sustained[best] = true;
      modal.block<2, 2>(best, best) << std::cos(target), std::sin(target), -std::sin(target),
          std::cos(target);
    }
  }
  // Every other pole inside `radius`.
  for (int c = 0; c < n;) {
    const bool pair = c + 1 < n && modal(c, c + 1) != 0.0;
    const int size = pair ? 2 : 1;
    if (!sustained[c]) {
      const double mod = pair ? std::hypot(modal(c, c), modal(c, c + 1)) : std::abs(modal(c, c));
      if (mod > radius) modal.block(c, c, size, size) *= radius / mod;
    }
    c += size;
  }
  const Eigen::MatrixXd t_inv = t.inverse();
  model->A = modal;
  model->B = t_inv * model->B;
  model->C = model->C * t;
  return before;
}

}  // namespace stride
