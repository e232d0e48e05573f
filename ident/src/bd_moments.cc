#include "stride/ident/bd_moments.h"

#include <Eigen/Cholesky>
#include <cmath>
#include <stdexcept>
#include <string>

namespace stride {

int BdLags(double radius) {
  if (!(radius > 0.0 && radius < 1.0)) return 0;
  const int lags = static_cast<int>(std::ceil(std::log(1e-8) / std::log(radius)));
  return lags <= kMaxBdLags ? std::max(lags, 1) : 0;
}

BdMoments BdMomentsOf(const std::vector<Experiment>& experiments, int lags) {
  if (experiments.empty() || lags < 1 || lags > kMaxBdLags) {
    throw std::invalid_argument("BdMomentsOf: expected experiments and lags in [1, " +
                                std::to_string(kMaxBdLags) + "], got " + std::to_string(lags));
  }
  BdMoments mo;
  mo.lags = lags;
  mo.m = static_cast<int>(experiments[0].u.cols());
  mo.p = static_cast<int>(experiments[0].y.cols());
  const int m = mo.m, p = mo.p, w = lags + 1;
  mo.ruu.assign(w * w, Eigen::MatrixXd::Zero(m, m));
  mo.ryu.assign(w, Eigen::MatrixXd::Zero(p, m));
  auto at = [w](int k, int l) { return (k + 1) * w + (l + 1); };
  for (const Experiment& e : experiments) {
    if (e.u.cols() != m || e.y.cols() != p || e.u.rows() != e.y.rows()) {
      throw std::invalid_argument("BdMomentsOf: experiments differ in size (expected " +
                                  std::to_string(m) + " inputs and " + std::to_string(p) +
                                  " outputs on the same samples)");
    }
    const int t_count = static_cast<int>(e.y.rows());
    // First row and column directly: u(t) u(t-1-l)^T; the output products y(t) u(t-1-k)^T.
    for (int l = -1; l < lags; ++l) {
      Eigen::MatrixXd s = Eigen::MatrixXd::Zero(m, m);
      Eigen::MatrixXd q = Eigen::MatrixXd::Zero(p, m);
      for (int t = l + 1; t < t_count; ++t) {
        s.noalias() += e.u.row(t).transpose() * e.u.row(t - 1 - l);
        q.noalias() += e.y.row(t).transpose() * e.u.row(t - 1 - l);
      }
      mo.ruu[at(-1, l)] += s;
      if (l >= 0) mo.ruu[at(l, -1)] += s.transpose();
      mo.ryu[l + 1] += q;
    }
    // Along each diagonal, one lag further drops the experiment's last product:
    // R(k+1, l+1) = R(k, l) - u(T-2-k) u(T-2-l)^T.
    for (int k = -1; k + 1 < lags; ++k) {
      for (int l = -1; l + 1 < lags; ++l) {
        const int a = t_count - 2 - k, b = t_count - 2 - l;
        if (a >= 0 && b >= 0)
          mo.ruu[at(k + 1, l + 1)].noalias() -= e.u.row(a).transpose() * e.u.row(b);
      }
    }
    Experiment head;
    const int h = std::min(t_count, lags);
    head.u = e.u.topRows(h);
    head.y = e.y.topRows(h);
    mo.heads.push_back(std::move(head));
  }
  // Each diagonal cell so far holds minus its experiments' end terms; adding the cell one lag
  // back along the diagonal (already complete, in this order) completes it.
  for (int k = 0; k < lags; ++k) {
    for (int l = 0; l < lags; ++l) mo.ruu[at(k, l)] += mo.ruu[at(k - 1, l - 1)];
  }
  return mo;
}

void BdLeastSquaresFromMoments(const BdMoments& mo, const Eigen::Ref<const Eigen::MatrixXd>& A,
                               const Eigen::Ref<const Eigen::MatrixXd>& C, Eigen::MatrixXd* B,
                               Eigen::MatrixXd* D, double relative_ridge,
                               const std::function<void(double)>& progress) {
  const auto report = [&progress](double fraction) {
    if (progress) progress(fraction);
  };
  const int n = static_cast<int>(A.rows()), m = mo.m, p = mo.p, lags = mo.lags, w = lags + 1;
  if (mo.empty() || A.cols() != n || C.cols() != n || C.rows() != p) {
    throw std::invalid_argument("BdLeastSquaresFromMoments: expected square A and C with " +
                                std::to_string(n) + " columns and " + std::to_string(p) +
                                " rows, and moments");
  }
  auto at = [w](int k, int l) { return (k + 1) * w + (l + 1); };
  // C A^k and the products (C A^k)^T (C A^l).
  std::vector<Eigen::MatrixXd> ca(lags);
  ca[0] = C;
  for (int k = 1; k < lags; ++k) ca[k] = ca[k - 1] * A;
  std::vector<Eigen::MatrixXd> mkl(lags * lags);
  for (int k = 0; k < lags; ++k) {
    report(0.2 * k / lags);
    for (int l = 0; l < lags; ++l) mkl[k * lags + l] = ca[k].transpose() * ca[l];
  }
  const int nb = n * m, nd = p * m, shared = nb + nd;
  // Shared block [vec(B); vec(D)] of the normal equations and its right-hand side.
  Eigen::MatrixXd s = Eigen::MatrixXd::Zero(shared, shared);
  Eigen::VectorXd r = Eigen::VectorXd::Zero(shared);
  for (int k = 0; k < lags; ++k) {
    report(0.2 + 0.3 * k / lags);
    for (int l = 0; l < lags; ++l) {
      const Eigen::MatrixXd& ruu = mo.ruu[at(k, l)];
      const Eigen::MatrixXd& mm = mkl[k * lags + l];
      for (int a = 0; a < m; ++a)
        for (int b = 0; b < m; ++b) s.block(a * n, b * n, n, n).noalias() += ruu(a, b) * mm;
    }
    const Eigen::MatrixXd& rud = mo.ruu[at(k, -1)];
    for (int a = 0; a < m; ++a)
      for (int b = 0; b < m; ++b)
        s.block(a * n, nb + b * p, n, p).noalias() += rud(a, b) * ca[k].transpose();
    r.head(nb).reshaped(n, m).noalias() += ca[k].transpose() * mo.ryu[k + 1];
  }
  s.block(nb, 0, nd, nb) = s.block(0, nb, nb, nd).transpose();
  const Eigen::MatrixXd& r00 = mo.ruu[at(-1, -1)];
  for (int a = 0; a < m; ++a)
    for (int b = 0; b < m; ++b)
      s.block(nb + a * p, nb + b * p, p, p).diagonal().array() += r00(a, b);
  r.tail(nd) = mo.ryu[0].reshaped();
  // Initial states, one per experiment: their blocks are eliminated (Schur complement).
  std::vector<Eigen::MatrixXd> x_sh, z;
  std::vector<Eigen::VectorXd> rx;
  double diag_sum = s.diagonal().sum();
  for (const Experiment& h : mo.heads) {
    report(0.5 + 0.2 * x_sh.size() / std::max<size_t>(1, mo.heads.size()));
    const int t_count = static_cast<int>(h.y.rows());
    Eigen::MatrixXd xs = Eigen::MatrixXd::Zero(n, shared), zz = Eigen::MatrixXd::Zero(n, n);
    Eigen::VectorXd rr = Eigen::VectorXd::Zero(n);
    for (int t = 0; t < t_count; ++t) {
      zz.noalias() += mkl[t * lags + t];
      rr.noalias() += ca[t].transpose() * h.y.row(t).transpose();
      for (int k = 0; k < t; ++k) {  // (C A^t)^T C A^k B u(t-1-k)
        for (int a = 0; a < m; ++a)
          xs.middleCols(a * n, n).noalias() += h.u(t - 1 - k, a) * mkl[t * lags + k];
      }
      for (int b = 0; b < m; ++b)
        xs.middleCols(nb + b * p, p).noalias() += h.u(t, b) * ca[t].transpose();
    }
    diag_sum += zz.diagonal().sum();
    x_sh.push_back(std::move(xs));
    z.push_back(std::move(zz));
    rx.push_back(std::move(rr));
  }
  const double q = shared + static_cast<double>(n) * mo.heads.size();
  const double ridge = relative_ridge * std::max(diag_sum / q, 1e-300);
  s.diagonal().array() += ridge;
  for (size_t e = 0; e < z.size(); ++e) {
    report(0.7 + 0.25 * e / z.size());
    z[e].diagonal().array() += ridge;
    const Eigen::LDLT<Eigen::MatrixXd> ze(z[e]);
    const Eigen::MatrixXd zx = ze.solve(x_sh[e]);  // Z^-1 X^T (n x shared)
    s.noalias() -= x_sh[e].transpose() * zx;
    r.noalias() -= zx.transpose() * rx[e];
  }
  const Eigen::VectorXd theta = s.ldlt().solve(r);
  *B = theta.head(nb).reshaped(n, m);
  *D = theta.tail(nd).reshaped(p, m);
  report(1.0);
}

}  // namespace stride
