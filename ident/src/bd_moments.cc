#include "stride/ident/bd_moments.h"

#include <Eigen/Cholesky>
#include <cmath>
#include <complex>
#include <stdexcept>
#include <string>

namespace stride {

// Cut at 1e-6: B and D then match the exact pass to a few 1e-6 (relative, on the walking data),
// far under the ridge's 3 %; at 1e-8 the poles <= 0.8 of the legs needed 83 lags (past the
// moments' limit of then, 64), and 0.9 would need 176 instead of 132.
int BdLags(double radius) {
  if (!(radius > 0.0 && radius < 1.0)) return 0;
  const int lags = static_cast<int>(std::ceil(std::log(1e-6) / std::log(radius)));
  return lags <= kMaxBdLags ? std::max(lags, 1) : 0;
}

namespace {

// Head f's inputs against head e's: per input +1 or -1 where u_f = sign u_e (0 where both are
// zero), or an empty vector when they are not sign twins. Equal to 1e-10 of each input's
// largest magnitude (a mirror's inputs are its original's to a few 1e-15).
Eigen::VectorXd TwinSigns(const Eigen::MatrixXd& ue, const Eigen::MatrixXd& uf) {
  if (ue.rows() != uf.rows() || ue.cols() != uf.cols()) return {};
  Eigen::VectorXd signs = Eigen::VectorXd::Zero(ue.cols());
  for (Eigen::Index a = 0; a < ue.cols(); ++a) {
    const double scale = std::max(ue.col(a).cwiseAbs().maxCoeff(), uf.col(a).cwiseAbs().maxCoeff());
    if (scale == 0.0) continue;
    const double tol = 1e-10 * scale;
    if ((uf.col(a) - ue.col(a)).cwiseAbs().maxCoeff() <= tol) {
      signs(a) = 1.0;
    } else if ((uf.col(a) + ue.col(a)).cwiseAbs().maxCoeff() <= tol) {
      signs(a) = -1.0;
    } else {
      return {};
    }
  }
  return signs;
}

void FindSignTwins(BdMoments* mo) {
  const int count = static_cast<int>(mo->heads.size());
  std::vector<int> twin_of(count, -1);
  std::vector<char> taken(count, 0);
  Eigen::VectorXd signs = Eigen::VectorXd::Zero(mo->m);
  int found = 0;
  for (int f = 1; f < count; ++f) {
    for (int e = 0; e < f; ++e) {
      if (taken[e] || twin_of[e] >= 0) continue;
      const Eigen::VectorXd s = TwinSigns(mo->heads[e].u, mo->heads[f].u);
      if (s.size() == 0) continue;
      // One set of flips for every twin: where both are known they agree.
      if (((s.array() * signs.array()) < 0.0).any()) continue;
      signs = (signs.array() == 0.0).select(s, signs);
      twin_of[f] = e;
      taken[e] = taken[f] = 1;
      ++found;
      break;
    }
  }
  if (found == 0) return;
  mo->twin_of = std::move(twin_of);
  // An input that is zero in every twin's head takes either sign.
  mo->twin_signs = (signs.array() == 0.0).select(1.0, signs);
}

}  // namespace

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
  mo.ruu_first.assign(w, Eigen::MatrixXd::Zero(m, m));
  mo.ryu.assign(w, Eigen::MatrixXd::Zero(p, m));
  // The experiments' last `lags` inputs, latest first: row e, columns j m .. j m + m - 1 hold
  // u(T - 1 - j) (zero before the experiment's start).
  Eigen::MatrixXd ends = Eigen::MatrixXd::Zero(static_cast<Eigen::Index>(experiments.size()),
                                               static_cast<Eigen::Index>(lags) * m);
  for (size_t ei = 0; ei < experiments.size(); ++ei) {
    const Experiment& e = experiments[ei];
    if (e.u.cols() != m || e.y.cols() != p || e.u.rows() != e.y.rows()) {
      throw std::invalid_argument("BdMomentsOf: experiments differ in size (expected " +
                                  std::to_string(m) + " inputs and " + std::to_string(p) +
                                  " outputs on the same samples)");
    }
    const int t_count = static_cast<int>(e.y.rows());
    // The first row: u(t) u(t-1-l)^T and y(t) u(t-1-l)^T summed over t, one product per lag.
    for (int l = -1; l < lags && l + 1 < t_count; ++l) {
      const int rows = t_count - 1 - l;
      const auto earlier = e.u.topRows(rows);
      mo.ruu_first[l + 1].noalias() += e.u.bottomRows(rows).transpose() * earlier;
      mo.ryu[l + 1].noalias() += e.y.bottomRows(rows).transpose() * earlier;
    }
    for (int j = 0; j < lags && j < t_count; ++j)
      ends.row(ei).segment(j * m, m) = e.u.row(t_count - 1 - j);
    Experiment head;
    const int h = std::min(t_count, lags);
    head.u = e.u.topRows(h);
    head.y = e.y.topRows(h);
    mo.heads.push_back(std::move(head));
  }
  mo.ends = std::move(ends);
  FindSignTwins(&mo);
  return mo;
}

namespace {

// R(k, l) for k, l in [0, lags) and the input pairs a <= b, as one (lags m (m + 1) / 2) x lags
// matrix: row k + lags (b (b + 1) / 2 + a), column l holds R(k, l)(a, b) (the pairs b < a are
// R(l, k)(b, a)). One lag further along a diagonal drops each experiment's last product:
// R(i, i') = R(i-1, i'-1) - F(i, i'), with F(i, i') the sum over experiments of
// u(T-1-i) u(T-1-i')^T, all of them one product of the ends (block (i, i') of ends^T ends).
Eigen::MatrixXd RuuByLag(const BdMoments& mo) {
  const int m = mo.m, lags = mo.lags;
  Eigen::MatrixXd f = Eigen::MatrixXd::Zero(mo.ends.cols(), mo.ends.cols());
  f.selfadjointView<Eigen::Lower>().rankUpdate(mo.ends.transpose());
  f = f.selfadjointView<Eigen::Lower>();
  Eigen::MatrixXd by_lag(static_cast<Eigen::Index>(lags) * m * (m + 1) / 2, lags);
  for (int b = 0; b < m; ++b) {
    for (int a = 0; a <= b; ++a) {
      const int row0 = lags * (b * (b + 1) / 2 + a);
      for (int i2 = 0; i2 < lags; ++i2) {
        for (int i = 0; i < lags; ++i) {
          // R(i-1, i'-1): from the first row (R(-1, l)) and column (R(k, -1) = R(-1, k)^T).
          const double before = i > 0 && i2 > 0 ? by_lag(row0 + i - 1, i2 - 1)
                                : i == 0      ? mo.ruu_first[i2](a, b)
                                              : mo.ruu_first[i](b, a);
          by_lag(row0 + i, i2) = before - f(i * m + a, i2 * m + b);
        }
      }
    }
  }
  return by_lag;
}

// The start of each diagonal block when A is in real modal form: 1 x 1 blocks and 2 x 2
// rotation-scalings [[a, b], [-b, a]], zeros elsewhere (what Stabilise leaves). Empty when it is
// not.
std::vector<int> ModalBlocks(const Eigen::Ref<const Eigen::MatrixXd>& A) {
  const int n = static_cast<int>(A.rows());
  std::vector<int> starts, block_of(n);
  for (int c = 0; c < n;) {
    const bool pair = c + 1 < n && A(c, c + 1) != 0.0;
    if (pair && (A(c + 1, c) != -A(c, c + 1) || A(c + 1, c + 1) != A(c, c))) return {};
    block_of[c] = static_cast<int>(starts.size());
    if (pair) block_of[c + 1] = block_of[c];
    starts.push_back(c);
    c += pair ? 2 : 1;
  }
  for (int j = 0; j < n; ++j)
    for (int i = 0; i < n; ++i)
      if (block_of[i] != block_of[j] && A(i, j) != 0.0) return {};
  return starts;
}

// The B block of the normal equations, sum over k, l of Ruu(k, l)(a, b) (C A^k)^T C A^l in block
// (a, b), for A in real modal form. Then A^k = sum over q of w_q(k) E_q with n fixed matrices E_q
// (per 1 x 1 block e_c e_c^T with w = lambda^k; per 2 x 2 block [[a, b], [-b, a]] the identity
// and the rotation J = [[0, 1], [-1, 0]] on its two states, with w = Re and Im of mu^k, mu = a +
// i b), and the block is sum over q, q' of S_qq'(a, b) E_q^T C^T C E_q', S_qq' = sum over k, l of
// w_q(k) w_q'(l) Ruu(k, l): one product with the n^2 x n^2 matrix of the E_q^T C^T C E_q'.
// Each S comes in closed form from the moments' recursion R(k, l) = R(k-1, l-1) - F(k, l) (F the
// experiments' last products): for powers of mu and nu (complex, |mu nu| < 1),
// S(mu, nu) (1 - mu nu) = P(nu) + (P(mu) - R(-1, -1))^T - Z(mu)^T Z(nu), with P(nu) the first
// row's sum of nu^(l+1) R(-1, l) and Z(mu) the experiments' last inputs weighted by mu^j (the sums
// run to `lags`, where the powers are under 1e-6 of their start); the real sequences' S are the
// real and imaginary parts of S(mu, nu) and S(mu, conj nu). It reads the first row and the ends
// (0.2 MB for a leg) instead of every lag pair (19 MB at 132 lags: the plain x86-64 build's
// order change, left leg n = 10, took 18 ms, 4 of them packing that matrix for the product).
void ModalBBlock(const BdMoments& mo, const Eigen::Ref<const Eigen::MatrixXd>& A,
                 const Eigen::Ref<const Eigen::MatrixXd>& C, const std::vector<int>& starts,
                 Eigen::MatrixXd* s) {
  using Complex = std::complex<double>;
  using ComplexMatrix = Eigen::Matrix<Complex, Eigen::Dynamic, Eigen::Dynamic>;
  const int n = static_cast<int>(A.rows()), m = mo.m, lags = mo.lags;
  const int experiments = static_cast<int>(mo.ends.rows());
  const int modes = static_cast<int>(starts.size());
  std::vector<int> size(n, 0), start(n, 0);
  std::vector<Complex> base(modes);
  std::vector<int> mode_size(modes);
  // Per mode: P(mu), (P(mu) - R(-1, -1))^T and Z(mu).
  std::vector<ComplexMatrix> p_of(modes), pt_of(modes), z_of(modes);
  for (int b = 0; b < modes; ++b) {
    const int c = starts[b];
    const int sz = b + 1 < modes ? starts[b + 1] - c : n - c;
    mode_size[b] = sz;
    base[b] = sz == 1 ? Complex(A(c, c), 0.0) : Complex(A(c, c), A(c, c + 1));
    for (int i = c; i < c + sz; ++i) {
      size[i] = sz;
      start[i] = c;
    }
    // P(mu) = sum over j of mu^j R(-1, j-1) and Z(mu) = sum over j of mu^j (row e: u_e(T-1-j)),
    // their real and imaginary parts summed apart (real products, not complex ones).
    Eigen::MatrixXd p_re = Eigen::MatrixXd::Zero(m, m), p_im = Eigen::MatrixXd::Zero(m, m);
    Eigen::MatrixXd z_re = Eigen::MatrixXd::Zero(experiments, m), z_im = z_re;
    Complex power(1.0, 0.0);
    for (int j = 0; j <= lags; ++j, power *= base[b]) {
      p_re += power.real() * mo.ruu_first[j];
      if (sz == 2) p_im += power.imag() * mo.ruu_first[j];
      if (j == lags) break;
      z_re += power.real() * mo.ends.middleCols(j * m, m);
      if (sz == 2) z_im += power.imag() * mo.ends.middleCols(j * m, m);
    }
    p_of[b] = p_re.cast<Complex>() + Complex(0.0, 1.0) * p_im.cast<Complex>();
    pt_of[b] = (p_of[b] - mo.ruu_first[0].cast<Complex>()).transpose();
    z_of[b] = z_re.cast<Complex>() + Complex(0.0, 1.0) * z_im.cast<Complex>();
  }
  auto closed_form = [&](int b1, const Complex& nu, const ComplexMatrix& p_nu,
                         const ComplexMatrix& z_nu) {
    return ComplexMatrix((p_nu + pt_of[b1] - z_of[b1].transpose() * z_nu) /
                         (1.0 - base[b1] * nu));
  };
  // p(q + n q', a + m b) = S_qq'(a, b), mode pair by mode pair.
  Eigen::MatrixXd p(n * n, m * m);
  for (int b2 = 0; b2 < modes; ++b2) {
    const Complex nu = base[b2];
    for (int b1 = 0; b1 < modes; ++b1) {
      const ComplexMatrix s1 = closed_form(b1, nu, p_of[b2], z_of[b2]);
      // With conj(nu): P and Z of the conjugate are the conjugates (the moments are real).
      const bool pair2 = mode_size[b2] == 2;
      const ComplexMatrix s2 = pair2 ? closed_form(b1, std::conj(nu), p_of[b2].conjugate(),
                                                   z_of[b2].conjugate())
                                     : s1;
      for (int d1 = 0; d1 < mode_size[b1]; ++d1) {
        for (int d2 = 0; d2 < mode_size[b2]; ++d2) {
          // d = 0: the real part of the powers, 1: the imaginary part.
          Eigen::MatrixXd v;
          if (d1 == 0 && d2 == 0) v = 0.5 * (s1 + s2).real();
          if (d1 == 1 && d2 == 1) v = 0.5 * (s2 - s1).real();
          if (d1 == 0 && d2 == 1) v = 0.5 * (s1 - s2).imag();
          if (d1 == 1 && d2 == 0) v = 0.5 * (s1 + s2).imag();
          const int q1 = starts[b1] + d1, q2 = starts[b2] + d2;
          p.row(q1 + n * q2) = v.reshaped().transpose();  // (a + m b)
        }
      }
    }
  }
  // E_q on its block: 1, the identity (real part) or J (imaginary part).
  auto e_of = [&](int q) {
    Eigen::Matrix2d e = Eigen::Matrix2d::Identity();
    if (size[q] == 2 && q != start[q]) e << 0.0, 1.0, -1.0, 0.0;
    return e;
  };
  const Eigen::MatrixXd g = C.transpose() * C;
  // t(i + n j, q + n q') = (E_q^T G E_q')(i, j), non-zero only on q's block rows, q''s columns.
  Eigen::MatrixXd t = Eigen::MatrixXd::Zero(n * n, n * n);
  for (int q2 = 0; q2 < n; ++q2) {
    const Eigen::Matrix2d e2 = e_of(q2);
    const int c2 = start[q2], z2 = size[q2];
    for (int q1 = 0; q1 < n; ++q1) {
      const Eigen::Matrix2d e1 = e_of(q1);
      const int c1 = start[q1], z1 = size[q1];
      const Eigen::MatrixXd k = e1.topLeftCorner(z1, z1).transpose() * g.block(c1, c2, z1, z2) *
                                e2.topLeftCorner(z2, z2);
      for (int j = 0; j < z2; ++j)
        for (int i = 0; i < z1; ++i) t((c1 + i) + n * (c2 + j), q1 + n * q2) = k(i, j);
    }
  }
  const Eigen::MatrixXd blocks = t * p;  // (i + n j, a + m b)
  for (int b = 0; b < m; ++b)
    for (int a = 0; a < m; ++a) s->block(a * n, b * n, n, n) = blocks.col(a + m * b).reshaped(n, n);
}

}  // namespace

void BdLeastSquaresFromMoments(const BdMoments& mo, const Eigen::Ref<const Eigen::MatrixXd>& A,
                               const Eigen::Ref<const Eigen::MatrixXd>& C, Eigen::MatrixXd* B,
                               Eigen::MatrixXd* D, double relative_ridge,
                               const std::function<void(double)>& progress) {
  const auto report = [&progress](double fraction) {
    if (progress) progress(fraction);
  };
  const int n = static_cast<int>(A.rows()), m = mo.m, p = mo.p, lags = mo.lags;
  if (mo.empty() || A.cols() != n || C.cols() != n || C.rows() != p) {
    throw std::invalid_argument("BdLeastSquaresFromMoments: expected square A and C with " +
                                std::to_string(n) + " columns and " + std::to_string(p) +
                                " rows, and moments");
  }
  report(0.0);
  // psi = [C, C A, ..., C A^(lags-1)].
  Eigen::MatrixXd psi(p, n * lags);
  psi.leftCols(n) = C;
  for (int k = 1; k < lags; ++k) psi.middleCols(k * n, n) = psi.middleCols((k - 1) * n, n) * A;
  auto ca = [&psi, n](int k) { return psi.middleCols(k * n, n); };
  report(0.1);
  const int nb = n * m, nd = p * m, shared = nb + nd;
  // Shared block [vec(B); vec(D)] of the normal equations and its right-hand side.
  Eigen::MatrixXd s = Eigen::MatrixXd::Zero(shared, shared);
  Eigen::VectorXd r = Eigen::VectorXd::Zero(shared);
  // Its B block, sum over k, l of Ruu(k, l)(a, b) (C A^k)^T C A^l in block (a, b): for A in
  // real modal form through the powers' n sequences (ModalBBlock); else as one matrix product
  // over the pairs k <= l: column (k, l) of `pairs` holds Ruu(k, l) (halved on the diagonal), of
  // `m_cols` (C A^k)^T C A^l, flattened; the pairs l < k are the same products transposed
  // (Ruu(l, k) = Ruu(k, l)^T).
  if (mo.ends.cols() != static_cast<Eigen::Index>(lags) * m ||
      static_cast<int>(mo.ruu_first.size()) != lags + 1) {
    throw std::invalid_argument(
        "BdLeastSquaresFromMoments: moments without their first row or ends");
  }
  const std::vector<int> blocks = ModalBlocks(A);
  if (!blocks.empty()) {
    report(0.3);
    ModalBBlock(mo, A, C, blocks, &s);
  } else {
    // All the products (C A^k)^T C A^l at once: block (k, l) of psi^T psi; only the blocks
    // k >= l are used (the others are their transposes).
    Eigen::MatrixXd products = Eigen::MatrixXd::Zero(n * lags, n * lags);
    products.selfadjointView<Eigen::Lower>().rankUpdate(psi.transpose());
    for (int k = 0; k < lags; ++k) {
      auto diag = products.block(k * n, k * n, n, n);
      diag.triangularView<Eigen::StrictlyUpper>() = diag.transpose();
    }
    // (C A^k)^T C A^l for k >= l.
    auto mkl = [&products, n](int k, int l) { return products.block(k * n, l * n, n, n); };
    const Eigen::MatrixXd by_lag = RuuByLag(mo);
    auto ruu = [&by_lag, lags](int k, int l, int a, int b) {  // R(k, l)(a, b)
      return a <= b ? by_lag(k + lags * (b * (b + 1) / 2 + a), l)
                    : by_lag(l + lags * (a * (a + 1) / 2 + b), k);
    };
    const int pairs = lags * (lags + 1) / 2;
    Eigen::MatrixXd ruu_pairs(m * m, pairs), m_cols(n * n, pairs);
    int col = 0;
    for (int k = 0; k < lags; ++k) {
      for (int l = k; l < lags; ++l, ++col) {
        for (int b = 0; b < m; ++b)
          for (int a = 0; a < m; ++a) ruu_pairs(a + m * b, col) = ruu(k, l, a, b);
        if (l == k) ruu_pairs.col(col) *= 0.5;
        m_cols.col(col).reshaped(n, n) = mkl(l, k).transpose();
      }
    }
    report(0.3);
    const Eigen::MatrixXd sum = ruu_pairs * m_cols.transpose();  // (a + b m, i + j n)
    for (int b = 0; b < m; ++b) {
      for (int a = 0; a < m; ++a) {
        s.block(a * n, b * n, n, n) +=
            sum.row(a + b * m).reshaped(n, n) + sum.row(b + a * m).reshaped(n, n).transpose();
      }
    }
  }
  report(0.45);
  // The B-D block, sum over k of Ruu(k, -1)(a, b) (C A^k)^T in block (a, b), one product too.
  // ca_cols: column k holds (C A^k)^T (n x p), flattened; as an n x (p lags) matrix, the blocks
  // (C A^k)^T side by side.
  Eigen::MatrixXd ca_cols(n * p, lags);
  {
    Eigen::MatrixXd rud_cols(m * m, lags);
    for (int k = 0; k < lags; ++k) {
      rud_cols.col(k) = mo.ruu_first[k + 1].transpose().reshaped();  // R(k, -1)
      ca_cols.col(k).reshaped(n, p) = ca(k).transpose();
      r.head(nb).reshaped(n, m).noalias() += ca(k).transpose() * mo.ryu[k + 1];
    }
    const Eigen::MatrixXd sum = rud_cols * ca_cols.transpose();  // (a + b m, i + q n)
    for (int b = 0; b < m; ++b)
      for (int a = 0; a < m; ++a)
        s.block(a * n, nb + b * p, n, p) += sum.row(a + b * m).reshaped(n, p);
  }
  s.block(nb, 0, nd, nb) = s.block(0, nb, nb, nd).transpose();
  const Eigen::MatrixXd& r00 = mo.ruu_first[0];
  for (int a = 0; a < m; ++a)
    for (int b = 0; b < m; ++b)
      s.block(nb + a * p, nb + b * p, p, p).diagonal().array() += r00(a, b);
  r.tail(nd) = mo.ryu[0].reshaped();
  // Initial states, one per experiment: their blocks are eliminated (Schur complement).
  std::vector<Eigen::MatrixXd> x_sh, z;
  std::vector<Eigen::VectorXd> rx;
  double diag_sum = s.diagonal().sum();
  // The initial states' coupling to B, sum over k < t < T of (C A^t)^T C A^k u(t-1-k)(a): the
  // input depends only on s = t-1-k, so it is the sum over s of u(s)(a) V_T(s), with V_T(s) the
  // sum over t in (s, T) of (C A^t)^T C A^(t-1-s), one V for each head length T (every head is
  // `lags` long but a shorter experiment's). Summed pair by pair it took 4 ms of the 15.
  // Per experiment, its coupling to D, sum over t of u(t)(b) (C A^t)^T, and its right-hand side,
  // sum over t of (C A^t)^T y(t), are products with ca_cols too, and its Z, sum over t of
  // (C A^t)^T C A^t, depends on its head's length only. (Term by term, they took 2.4 of the 10 ms
  // of an order change with the mirrored clips' 32 experiments.)
  const int heads = static_cast<int>(mo.heads.size());
  // The partial observability Gramians P(N) = sum over j < N of (C A^j)^T C A^j, N <= lags, by
  // P(N + 1) = P(N) + (C A^N)^T C A^N; with them the V and Z of every head length. (Through all
  // the products (C A^k)^T C A^l, (n lags)^2 of them, they took 40 % of an order change at 132
  // lags.)
  std::vector<Eigen::MatrixXd> gramians(lags + 1, Eigen::MatrixXd::Zero(n, n));
  for (int j = 0; j < lags; ++j) {
    gramians[j + 1] = gramians[j];
    gramians[j + 1].noalias() += ca(j).transpose() * ca(j);
  }
  std::vector<Eigen::MatrixXd> v_of(lags + 1);  // by T: n^2 x (T - 1)
  // A sign twin's coupling X_f is its original's with each column's sign: the input's sign of
  // its B or D column (see the elimination below), so it is not formed.
  const bool twins = !mo.twin_of.empty();
  if (twins) {
    bool ok = static_cast<int>(mo.twin_of.size()) == heads && mo.twin_signs.size() == m;
    std::vector<char> used(mo.twin_of.size(), 0);
    for (int f = 0; ok && f < heads; ++f) {
      const int e = mo.twin_of[f];
      if (e < 0) continue;
      ok = e < f && mo.twin_of[e] < 0 && !used[e] && mo.heads[e].u.rows() == mo.heads[f].u.rows();
      used[e] = 1;
    }
    if (!ok) {
      throw std::invalid_argument(
          "BdLeastSquaresFromMoments: twin_of must name, for a head, one earlier head of its "
          "length that is no twin itself, and twin_signs one sign per input");
    }
  }
  auto twin_of = [&](int e) { return twins ? mo.twin_of[e] : -1; };
  report(0.6);
  for (const Experiment& h : mo.heads) {
    const int e = static_cast<int>(x_sh.size());
    report(0.6 + 0.1 * e / std::max(1, heads));
    const int t_count = static_cast<int>(h.y.rows());
    Eigen::MatrixXd xs;
    Eigen::VectorXd rr = Eigen::VectorXd::Zero(n);
    if (twin_of(e) < 0) xs = Eigen::MatrixXd::Zero(n, shared);
    if (t_count > 1 && twin_of(e) < 0) {
      Eigen::MatrixXd& v = v_of[t_count];
      if (v.size() == 0) {
        // V_T(s) = (A^(s+1))^T P(T-1-s), with P(N) the sum over j < N of (C A^j)^T C A^j.
        v.resize(n * n, t_count - 1);
        Eigen::MatrixXd power = A;  // A^(s+1)
        for (int si = 0; si + 1 < t_count; ++si) {
          v.col(si).reshaped(n, n).noalias() = power.transpose() * gramians[t_count - 1 - si];
          power = power * A;
        }
      }
      const Eigen::MatrixXd q = v * h.u.topRows(t_count - 1);  // (i + j n, a)
      for (int a = 0; a < m; ++a) xs.middleCols(a * n, n) = q.col(a).reshaped(n, n);
    }
    const Eigen::MatrixXd& zz = gramians[t_count];
    if (t_count > 0) {
      const auto cat = ca_cols.leftCols(t_count);
      if (twin_of(e) < 0) {
        const Eigen::MatrixXd xd = cat * h.u.topRows(t_count);  // (i + q n, b)
        for (int b = 0; b < m; ++b) xs.middleCols(nb + b * p, p) = xd.col(b).reshaped(n, p);
      }
      const Eigen::MatrixXd yt = h.y.topRows(t_count).transpose();  // p x T
      rr.noalias() = cat.reshaped(n, p * t_count) * yt.reshaped();
    }
    diag_sum += zz.diagonal().sum();
    x_sh.push_back(std::move(xs));
    z.push_back(zz);
    rx.push_back(std::move(rr));
  }
  const double q = shared + static_cast<double>(n) * mo.heads.size();
  const double ridge = relative_ridge * std::max(diag_sum / q, 1e-300);
  s.diagonal().array() += ridge;
  // S - sum of X_e^T Z_e^-1 X_e as products: with Z_e = L_e L_e^T, the rows L_e^-1 X_e of the
  // experiments stacked (Z_e holds the ridge: it is positive definite). A sign twin f of e has
  // the same head length, so the same Z, and X_f = X_e diag(sigma), sigma the sign of each
  // column's input: the pair's X_e^T Z^-1 X_e + diag(sigma) X_e^T Z^-1 X_e diag(sigma) is twice
  // X_e^T Z^-1 X_e where the two columns' signs agree and zero where they differ. So the pairs'
  // originals are stacked apart, and only the blocks of equal signs are formed: a quarter of the
  // products of stacking every experiment (with the mirrored training's 32 of them, an order
  // change of the left leg at n = 10 went 3.9 -> 2.9 ms, 7.2 -> 5.2 in the plain x86-64 build).
  const int count = static_cast<int>(z.size());
  std::vector<int> block(count, -1);  // an original's or a lone experiment's place in its stack
  int paired = 0, lone = 0;
  for (int e = 0; e < count; ++e) {
    if (twin_of(e) >= 0) {
      block[twin_of(e)] = paired++;
    }
  }
  for (int e = 0; e < count; ++e) {
    if (twin_of(e) < 0 && block[e] < 0) block[e] = paired + lone++;
  }
  Eigen::MatrixXd stacked(static_cast<Eigen::Index>(n) * (paired + lone), shared);
  Eigen::VectorXd sigma = Eigen::VectorXd::Ones(shared);
  if (twins) {
    for (int a = 0; a < m; ++a) {
      sigma.segment(a * n, n).setConstant(mo.twin_signs(a));
      sigma.segment(nb + a * p, p).setConstant(mo.twin_signs(a));
    }
  }
  // Originals come before their twins (twin_of[f] < f), so a twin's rows are ready.
  for (int e = 0; e < count; ++e) {
    report(0.7 + 0.2 * e / count);
    z[e].diagonal().array() += ridge;
    const Eigen::LLT<Eigen::MatrixXd> ze(z[e]);
    const Eigen::VectorXd ry = ze.matrixL().solve(rx[e]);
    if (twin_of(e) >= 0) {
      const auto rows = stacked.middleRows(static_cast<Eigen::Index>(n) * block[twin_of(e)], n);
      r.array() -= sigma.array() * (rows.transpose() * ry).array();
    } else {
      auto rows = stacked.middleRows(static_cast<Eigen::Index>(n) * block[e], n);
      rows = ze.matrixL().solve(x_sh[e]);
      r.noalias() -= rows.transpose() * ry;
    }
  }
  if (paired > 0) {
    const auto pairs = stacked.topRows(static_cast<Eigen::Index>(n) * paired);
    for (const double sign : {1.0, -1.0}) {
      std::vector<int> cols;
      for (int c = 0; c < shared; ++c)
        if (sigma(c) == sign) cols.push_back(c);
      if (cols.empty()) continue;
      const int k = static_cast<int>(cols.size());
      Eigen::MatrixXd part(pairs.rows(), k);
      for (int c = 0; c < k; ++c) part.col(c) = pairs.col(cols[c]);
      Eigen::MatrixXd g = Eigen::MatrixXd::Zero(k, k);
      g.selfadjointView<Eigen::Lower>().rankUpdate(part.transpose(), -2.0);
      // cols ascend, so g's lower triangle lands in s's.
      for (int j = 0; j < k; ++j)
        for (int i = j; i < k; ++i) s(cols[i], cols[j]) += g(i, j);
    }
  }
  if (lone > 0) {
    s.selfadjointView<Eigen::Lower>().rankUpdate(
        stacked.bottomRows(static_cast<Eigen::Index>(n) * lone).transpose(), -1.0);
  }
  report(0.9);
  // (Only the lower triangle of s is up to date from here.)
  const Eigen::LLT<Eigen::MatrixXd, Eigen::Lower> s_llt(s);
  const Eigen::VectorXd theta =
      s_llt.info() == Eigen::Success
          ? Eigen::VectorXd(s_llt.solve(r))
          : Eigen::VectorXd(Eigen::LDLT<Eigen::MatrixXd, Eigen::Lower>(s).solve(r));
  *B = theta.head(nb).reshaped(n, m);
  *D = theta.tail(nd).reshaped(p, m);
  report(1.0);
}

}  // namespace stride
