// SLICOT's MOESP (IB01AD with separate experiments, then IB01BD) as an independent oracle for
// our PO-MOESP: same data, same block rows, A and C of a given order.
#ifndef STRIDE_TESTS_IDENT_SLICOT_MOESP_H_
#define STRIDE_TESTS_IDENT_SLICOT_MOESP_H_

#include <Eigen/Core>
#include <cstddef>
#include <stdexcept>
#include <string>
#include <vector>

#include "stride/ident/po_moesp.h"

extern "C" {
void ib01ad_(const char* meth, const char* alg, const char* jobd, const char* batch,
             const char* conct, const char* ctrl, const int* nobr, const int* m, const int* l,
             const int* nsmp, const double* u, const int* ldu, const double* y, const int* ldy,
             int* n, double* r, const int* ldr, double* sv, const double* rcond, const double* tol,
             int* iwork, double* dwork, const int* ldwork, int* iwarn, int* info, size_t, size_t,
             size_t, size_t, size_t, size_t);
void ib01bd_(const char* meth, const char* job, const char* jobck, const int* nobr, const int* n,
             const int* m, const int* l, const int* nsmpl, double* r, const int* ldr, double* a,
             const int* lda, double* c, const int* ldc, double* b, const int* ldb, double* d,
             const int* ldd, double* q, const int* ldq, double* ry, const int* ldry, double* s,
             const int* lds, double* k, const int* ldk, const double* tol, int* iwork,
             double* dwork, const int* ldwork, int* bwork, int* iwarn, int* info, size_t, size_t,
             size_t);
}

namespace stride::testing {

struct SlicotResult {
  Eigen::MatrixXd A, C;
  Eigen::VectorXd singular_values;
};

// MOESP by SLICOT: IB01AD (METH = M, ALG = Q, BATCH = F/I/L, CONCT = N), then IB01BD (JOB = C).
inline SlicotResult SlicotMoesp(const std::vector<Experiment>& exps, int nobr, int n) {
  const int m = static_cast<int>(exps[0].u.cols()), l = static_cast<int>(exps[0].y.cols());
  const int rows = 2 * (m + l) * nobr;
  const int ldr = std::max(rows, 3 * m * nobr);
  Eigen::MatrixXd r = Eigen::MatrixXd::Zero(ldr, rows);
  Eigen::VectorXd sv(l * nobr);
  int max_nsmp = 0, nsmpl = 0;
  for (const Experiment& e : exps) {
    max_nsmp = std::max<int>(max_nsmp, static_cast<int>(e.y.rows()));
    nsmpl += static_cast<int>(e.y.rows());
  }
  const int ldwork = std::max(6 * rows, (max_nsmp + 2) * rows) + 10 * rows * rows;
  std::vector<double> dwork(ldwork);
  std::vector<int> iwork(std::max(3, (m + l) * nobr) + 100);
  const double rcond = 0.0, tol = -1.0;
  int order = 0, iwarn = 0, info = 0;
  for (size_t k = 0; k < exps.size(); ++k) {
    const char batch = exps.size() == 1 ? 'O' : k == 0 ? 'F' : k + 1 == exps.size() ? 'L' : 'I';
    const int nsmp = static_cast<int>(exps[k].y.rows());
    const int ldu = m > 0 ? nsmp : 1, ldy = nsmp;
    const Eigen::MatrixXd u = m > 0 ? exps[k].u : Eigen::MatrixXd::Zero(1, 1);
    ib01ad_("M", "Q", "N", &batch, "N", "N", &nobr, &m, &l, &nsmp, u.data(), &ldu, exps[k].y.data(),
            &ldy, &order, r.data(), &ldr, sv.data(), &rcond, &tol, iwork.data(), dwork.data(),
            &ldwork, &iwarn, &info, 1, 1, 1, 1, 1, 1);
    if (info != 0) throw std::runtime_error("IB01AD info = " + std::to_string(info));
  }
  SlicotResult res;
  res.singular_values = sv;
  res.A.resize(n, n);
  res.C.resize(l, n);
  const int lda = n, ldc = l, one = 1;
  double dummy = 0.0;
  std::vector<int> bwork(2 * n + 10);
  std::vector<int> iwork2(std::max({l * nobr, m * nobr + n, m * (n + l)}) + 100);
  const int ldwork2 = 10 * rows * rows + 100000;
  std::vector<double> dwork2(ldwork2);
  ib01bd_("M", "C", "N", &nobr, &n, &m, &l, &nsmpl, r.data(), &ldr, res.A.data(), &lda,
          res.C.data(), &ldc, &dummy, &one, &dummy, &one, &dummy, &one, &dummy, &one, &dummy, &one,
          &dummy, &one, &tol, iwork2.data(), dwork2.data(), &ldwork2, bwork.data(), &iwarn, &info,
          1, 1, 1);
  if (info != 0) throw std::runtime_error("IB01BD info = " + std::to_string(info));
  return res;
}

}  // namespace stride::testing

#endif  // STRIDE_TESTS_IDENT_SLICOT_MOESP_H_
