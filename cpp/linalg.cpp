// The linear algebra helpers of linalg.hpp (Eigen, and LAPACK's dgesdd through a pointer the bindings set).
#include "linalg.hpp"

#include <Eigen/QR>
#include <Eigen/SVD>

#include <algorithm>
#include <cmath>
#include <limits>

namespace uvms_wbc {

using Eigen::MatrixXd;
using Eigen::VectorXd;

MatrixXd select_rows(const MatrixXd& M, const std::vector<char>& mask) {
  int k = 0;
  for (char c : mask) k += c ? 1 : 0;
  MatrixXd out(k, M.cols());
  int r = 0;
  for (int i = 0; i < M.rows(); ++i)
    if (mask[i]) out.row(r++) = M.row(i);
  return out;
}

VectorXd select(const VectorXd& v, const std::vector<char>& mask) {
  int k = 0;
  for (char c : mask) k += c ? 1 : 0;
  VectorXd out(k);
  int r = 0;
  for (int i = 0; i < v.size(); ++i)
    if (mask[i]) out[r++] = v[i];
  return out;
}

void append(MatrixXd& A, const MatrixXd& B) {
  const Eigen::Index r = A.rows();
  if (r == 0) {
    A = B;
    return;
  }
  MatrixXd out(r + B.rows(), B.cols());
  out.topRows(r) = A;
  out.bottomRows(B.rows()) = B;
  A.swap(out);
}

void append(VectorXd& a, const VectorXd& b) {
  const Eigen::Index r = a.size();
  VectorXd out(r + b.size());
  out.head(r) = a;
  out.tail(b.size()) = b;
  a.swap(out);
}

VectorXd slack(const VectorXd& v, const VectorXd& lo, const VectorXd& hi) {
  return v - v.cwiseMax(lo).cwiseMin(hi);
}

namespace {

DgesddFn g_dgesdd = nullptr;

}  // namespace

void full_svd(const MatrixXd& M, MatrixXd& U, VectorXd& s, MatrixXd& V) {
  if (M.rows() == 0 || M.cols() == 0) {
    U = MatrixXd::Identity(M.rows(), M.rows());
    s.resize(0);
    V = MatrixXd::Identity(M.cols(), M.cols());
    return;
  }
  if (g_dgesdd != nullptr) {
    int m = static_cast<int>(M.rows()), n = static_cast<int>(M.cols());
    const int mn = std::min(m, n);
    MatrixXd A = M;  // dgesdd overwrites its input
    MatrixXd Vt(n, n);
    U.resize(m, m);
    s.resize(mn);
    // the workspace size scipy.linalg.lapack.dgesdd asks for by default (the oracle's svd): the blocking, so
    // the rounding, follows it
    int lwork = std::max(4 * mn * mn + std::max(m, n) + 9 * mn, 1);
    thread_local std::vector<double> work;
    thread_local std::vector<int> iwork;
    work.resize(lwork);
    iwork.resize(8 * mn);
    char jobz = 'A';
    int lda = m, ldu = m, ldvt = n, info = 0;
    g_dgesdd(&jobz, &m, &n, A.data(), &lda, s.data(), U.data(), &ldu, Vt.data(), &ldvt, work.data(), &lwork,
             iwork.data(), &info);
    if (info == 0) {
      V = Vt.transpose();
      return;
    }
  }
  Eigen::JacobiSVD<MatrixXd> svd(M, Eigen::ComputeFullU | Eigen::ComputeFullV);
  U = svd.matrixU();
  s = svd.singularValues();
  V = svd.matrixV();
}

void set_dgesdd(DgesddFn fn) { g_dgesdd = fn; }
bool has_dgesdd() { return g_dgesdd != nullptr; }

VectorXd ls_increment(const MatrixXd& U, const VectorXd& s, const MatrixXd& NV, int rank, const VectorXd& e,
                      const VectorXd& z, double lam) {
  if (lam == 0.0) {
    if (rank == 0) return VectorXd::Zero(NV.rows());
    VectorXd p = U.leftCols(rank).transpose() * e;
    p.array() /= s.head(rank).array();
    return NV.leftCols(rank) * p;
  }
  const VectorXd p = U.transpose() * e;
  const VectorXd c = NV.transpose() * z;
  const Eigen::Index k = s.size();
  VectorXd coef = -c;
  for (Eigen::Index i = 0; i < k; ++i) coef[i] = (s[i] * p[i] - lam * c[i]) / (s[i] * s[i] + lam);
  return NV * coef;
}

// The last n - k columns of W's Householder Q.
MatrixXd complement(const MatrixXd& W) {
  const Eigen::Index n = W.rows(), k = W.cols();
  if (k == 0) return MatrixXd::Identity(n, n);
  Eigen::HouseholderQR<MatrixXd> qr(W);
  return MatrixXd(qr.householderQ()).rightCols(n - k);
}

// One-sided Jacobi SVD of B (n x m, columns b_j): rotations of column pairs until every pair is orthogonal to
// rounding, B V = U diag(s). On return B holds U diag(s) (columns sorted by s, descending), V the rotations.
// Its singular values are accurate to rounding relative to ||B|| (as LAPACK's), so a rank decision on them is the
// SVD path's; a few sweeps suffice for the few rows of a level.
void jacobi_columns(MatrixXd& B, MatrixXd& V, VectorXd& s) {
  const Eigen::Index m = B.cols();
  V.setIdentity(m, m);
  constexpr double kEps = std::numeric_limits<double>::epsilon();
  for (int sweep = 0; sweep < 60; ++sweep) {
    bool rotated = false;
    for (Eigen::Index i = 0; i + 1 < m; ++i) {
      for (Eigen::Index j = i + 1; j < m; ++j) {
        const double a = B.col(i).squaredNorm(), b = B.col(j).squaredNorm(), c = B.col(i).dot(B.col(j));
        if (!(std::abs(c) > kEps * std::sqrt(a * b)) || a * b == 0.0) continue;
        rotated = true;
        const double zeta = (b - a) / (2.0 * c);
        const double t = (zeta >= 0.0 ? 1.0 : -1.0) / (std::abs(zeta) + std::sqrt(1.0 + zeta * zeta));
        const double cs = 1.0 / std::sqrt(1.0 + t * t), sn = cs * t;
        for (Eigen::Index k = 0; k < B.rows(); ++k) {
          const double x = B(k, i), y = B(k, j);
          B(k, i) = cs * x - sn * y;
          B(k, j) = sn * x + cs * y;
        }
        for (Eigen::Index k = 0; k < m; ++k) {
          const double x = V(k, i), y = V(k, j);
          V(k, i) = cs * x - sn * y;
          V(k, j) = sn * x + cs * y;
        }
      }
    }
    if (!rotated) break;
  }
  s = B.colwise().norm().transpose();
  for (Eigen::Index i = 0; i + 1 < m; ++i) {  // selection sort, descending (m is a level's row count)
    Eigen::Index best = i;
    for (Eigen::Index j = i + 1; j < m; ++j)
      if (s[j] > s[best]) best = j;
    if (best != i) {
      std::swap(s[i], s[best]);
      B.col(i).swap(B.col(best));
      V.col(i).swap(V.col(best));
    }
  }
}

void project_out(const MatrixXd& W, Eigen::Index k, Eigen::Ref<VectorXd> v) {
  if (k == 0) return;
  for (int pass = 0; pass < 2; ++pass) v.noalias() -= W.leftCols(k) * (W.leftCols(k).transpose() * v);
}

}  // namespace uvms_wbc
