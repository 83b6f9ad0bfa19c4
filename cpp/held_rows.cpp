// The held-rows active set of the cascade: the rows above a level (and the bounds) in the free coordinates
// (reduced_rows: constant rows dropped, parallel ones merged), and the closed form of an equality-only level
// whose least-squares step crosses them (held_rows_level: a primal active set, held_rows_step, ending on its
// held set's minimum-norm point, held_set_point, accepted only on its KKT conditions). Mirrors
// _reduced_rows, _held_rows_level, _held_rows_step and _held_set_point of the oracle tests/_python_cascade.py
// (which factors with numpy's SVD where held_rows_step and held_set_point use one-sided Jacobi rotations: the
// same points and multipliers to rounding, at a fraction of LAPACK's cost on these small matrices).
#include <algorithm>
#include <cmath>
#include <vector>

#include "cascade_internal.hpp"
#include "linalg.hpp"

namespace uvms_wbc {

using Eigen::MatrixXd;
using Eigen::VectorXd;

bool Cascade::reduced_rows(const CascadeState& st, Rows& out) const {
  const int d = st.free_dim();
  const int mc = static_cast<int>(st.C.rows());
  const int mb = has_bounds_ ? static_cast<int>(bounded_.size()) : 0;
  const int m0 = mc + mb;
  if (m0 == 0) return false;
  MatrixXd G(m0, d);
  VectorXd lo(m0), hi(m0), scale(m0);
  if (mc > 0) {
    const VectorXd v = st.C * st.z;
    if (st.full)
      G.topRows(mc) = st.C;
    else
      G.topRows(mc).noalias() = st.C * st.N;
    lo.head(mc) = st.cl - v;
    hi.head(mc) = st.cu - v;
    scale.head(mc) = st.csq;
  }
  for (int k = 0; k < mb; ++k) {
    const int i = bounded_[k];
    if (st.full) {
      G.row(mc + k).setZero();
      G(mc + k, i) = 1.0;
    } else {
      G.row(mc + k) = st.N.row(i);
    }
    lo[mc + k] = lb_[i] - st.z[i];
    hi[mc + k] = ub_[i] - st.z[i];
    scale[mc + k] = 1.0;
  }
  VectorXd sq = G.rowwise().squaredNorm();
  std::vector<char> keep(m0, 1);
  int m = m0;
  if (!st.full) {  // rows orthogonal to span(N) are constant from here on
    for (int i = 0; i < m0; ++i)
      if (!(sq[i] > kDeadRow * scale[i])) {
        keep[i] = 0;
        --m;
      }
  }
  if (m == 0) return false;
  if (m < m0) {
    G = select_rows(G, keep);
    lo = select(lo, keep);
    hi = select(hi, keep);
    sq = select(sq, keep);
  }
  // merge rows parallel in span(N) (bounds intersected): degenerate copies stalled ProxSuite
  if (m > 1) {
    const VectorXd nrm = sq.cwiseSqrt();
    const MatrixXd Un = nrm.cwiseInverse().asDiagonal() * G;
    const MatrixXd cos = Un * Un.transpose();
    int count = 0;
    for (int i = 0; i < m; ++i)
      for (int j = 0; j < m; ++j) count += std::abs(cos(i, j)) > kParallelCos ? 1 : 0;
    if (count > m) {
      std::vector<char> k2(m, 1);
      for (int i = 0; i < m; ++i) {
        if (!k2[i]) continue;
        for (int j = i + 1; j < m; ++j) {
          if (!(std::abs(cos(i, j)) > kParallelCos) || !k2[j]) continue;
          const double r = nrm[j] / nrm[i] * (cos(i, j) > 0.0 ? 1.0 : -1.0);  // G_j = r G_i
          double a = lo[j] / r, b = hi[j] / r;
          if (r < 0.0) std::swap(a, b);
          lo[i] = std::max(lo[i], a);
          hi[i] = std::min(hi[i], b);
          k2[j] = 0;
        }
        if (lo[i] > hi[i]) lo[i] = hi[i] = 0.5 * (lo[i] + hi[i]);  // only by rounding
      }
      G = select_rows(G, k2);
      lo = select(lo, k2);
      hi = select(hi, k2);
    }
  }
  out.G.swap(G);
  out.lo.swap(lo);
  out.hi.swap(hi);
  return true;
}

namespace {

// The held rows of lo <= G y <= hi (held[i] = +1 at its upper bound, -1 at its lower, 0 free) as the rows of
// A (k x d), their bounds b and their indices; false when none is held or more than d are (no point holds them).
bool gather_held(const MatrixXd& G, const VectorXd& lo, const VectorXd& hi, const std::vector<signed char>& held,
                 int d, MatrixXd& A, VectorXd& b, std::vector<int>& idx) {
  const int m = static_cast<int>(G.rows());
  int k = 0;
  for (int i = 0; i < m; ++i) k += held[i] != 0;
  if (k == 0 || k > d) return false;
  A.resize(k, d);
  b.resize(k);
  idx.resize(k);
  for (int i = 0, j = 0; i < m; ++i)
    if (held[i]) {
      A.row(j) = G.row(i);
      b[j] = held[i] > 0 ? hi[i] : lo[i];
      idx[j++] = i;
    }
  return true;
}

// The rest of the KKT conditions of a held set's point y with multipliers lam (one per held row): every held
// row's multiplier of the sign its bound asks, every row within its bounds (to rounding).
bool signs_and_rows_hold(const MatrixXd& G, const VectorXd& lo, const VectorXd& hi,
                         const std::vector<signed char>& held, const std::vector<int>& idx, const VectorXd& lam,
                         const VectorXd& y) {
  const double lam_tol = 1e-10 * (1.0 + lam.cwiseAbs().maxCoeff());
  for (int j = 0; j < static_cast<int>(idx.size()); ++j) {
    const double signed_lam = held[idx[j]] > 0 ? lam[j] : -lam[j];  // >= 0 at an optimum
    if (signed_lam < -lam_tol) return false;
  }
  const VectorXd v = G * y;
  for (int i = 0; i < static_cast<int>(G.rows()); ++i)
    if (v[i] - hi[i] - kRound > 0.0 || lo[i] - kRound - v[i] > 0.0) return false;
  return true;
}

}  // namespace

// The point of a held set as the minimum-norm choice: the held rows A y = b (their bounds) by A^+ b, then the
// least-squares step on the rest in null(A), minimum norm; true if its KKT conditions hold (every row within
// rounding, stationarity, every held row's multiplier of the right sign). The active set below ends with this
// point of its final held set when it is certified (it is the same point up to null(A) and null(M), and the
// one the level QP's tolerance would also leave), its own otherwise.
bool Cascade::held_set_point_svd(const MatrixXd& M, const VectorXd& e, const Rows& rows,
                             const std::vector<signed char>& held, VectorXd& y) const {
  const int d = static_cast<int>(M.cols());
  const double tol = opt.feasibility_tol;
  MatrixXd A;
  VectorXd b;
  std::vector<int> idx;
  if (!gather_held(rows.G, rows.lo, rows.hi, held, d, A, b, idx)) return false;
  MatrixXd UA, VA;
  VectorXd sA;
  full_svd(A, UA, sA, VA);
  const int rA = rank(sA);
  if (rA == 0) return false;
  const VectorXd yp = VA.leftCols(rA) * ((UA.leftCols(rA).transpose() * b).array() / sA.head(rA).array()).matrix();
  if (((A * yp - b).cwiseAbs().array() > tol).any()) return false;  // held rows that contradict each other
  y = yp;
  if (rA < d) {
    const MatrixXd Z = VA.rightCols(d - rA);
    const MatrixXd MZ = M * Z;
    MatrixXd U, V;
    VectorXd sv;
    full_svd(MZ, U, sv, V);
    const int r = rank(sv);
    if (r > 0) {
      const VectorXd res = e - M * yp;
      y += Z * (V.leftCols(r) * ((U.leftCols(r).transpose() * res).array() / sv.head(r).array()).matrix());
    }
  }
  const VectorXd g = M.transpose() * (M * y - e);
  const VectorXd lam = -(UA.leftCols(rA) * ((VA.leftCols(rA).transpose() * g).array() / sA.head(rA).array()).matrix());
  const double gscale = 1.0 + g.cwiseAbs().maxCoeff() + e.cwiseAbs().maxCoeff();
  if ((g + A.transpose() * lam).cwiseAbs().maxCoeff() > 1e-9 * gscale) return false;
  return signs_and_rows_hold(rows.G, rows.lo, rows.hi, held, idx, lam, y);
}

// The same point by one-sided Jacobi factorisations (with active_set; without it, the LAPACK version above, so
// that active_set = False is the cascade as it was to the bit).
bool Cascade::held_set_point(const MatrixXd& M, const VectorXd& e, const Rows& rows,
                             const std::vector<signed char>& held, VectorXd& y) const {
  const int d = static_cast<int>(M.cols());
  if (!opt.active_set) return held_set_point_svd(M, e, rows, held, y);
  const double tol = opt.feasibility_tol;
  MatrixXd A;
  VectorXd b;
  std::vector<int> idx;
  if (!gather_held(rows.G, rows.lo, rows.hi, held, d, A, b, idx)) return false;
  const MatrixXd AT = A.transpose();
  // A^T = Q diag(sA) VA^T (one-sided Jacobi; the first rA columns of Q made orthonormal): A^+ = Q diag(1/sA) VA^T
  MatrixXd Q = AT, VA;
  VectorXd sA;
  jacobi_columns(Q, VA, sA);
  const int rA = rank(sA);
  if (rA == 0) return false;
  for (int j = 0; j < rA; ++j) {
    Eigen::Ref<VectorXd> q = Q.col(j);
    q /= sA[j];
    project_out(Q, j, q);
    q /= q.norm();
  }
  const auto Qr = Q.leftCols(rA);
  const auto Vr = VA.leftCols(rA);
  const auto sr = sA.head(rA).array();
  const VectorXd yp = Qr * ((Vr.transpose() * b).array() / sr).matrix();
  if (((AT.transpose() * yp - b).cwiseAbs().array() > tol).any()) return false;  // held rows that contradict
  y = yp;
  if (rA < d) {
    // the least-squares step on the rest in null(A), minimum norm: (M P)^+ (e - M yp), P = I - Qr Qr^T
    MatrixXd B = M.transpose(), V;
    VectorXd sv;
    for (Eigen::Index j = 0; j < B.cols(); ++j) project_out(Q, rA, B.col(j));
    jacobi_columns(B, V, sv);
    const int r = rank(sv);
    const VectorXd res = e - M * yp;
    for (int j = 0; j < r; ++j) y.noalias() += B.col(j) * (V.col(j).dot(res) / (sv[j] * sv[j]));
  }
  const VectorXd g = M.transpose() * (M * y - e);
  const VectorXd lam = -(Vr * ((Qr.transpose() * g).array() / sr).matrix());
  const double gscale = 1.0 + g.cwiseAbs().maxCoeff() + e.cwiseAbs().maxCoeff();
  if ((g + AT * lam).cwiseAbs().maxCoeff() > 1e-9 * gscale) return false;
  return signs_and_rows_hold(rows.G, rows.lo, rows.hi, held, idx, lam, y);
}

// The closed form with binding rows held: min ||M y - e||^2 over lo <= G y <= hi, by a primal active set from
// the y given (feasible: y = 0 for a level, the current point meeting every row above; `held` returns the final
// held set): each step goes to the minimiser on the rows held so
// far, shortened at the first row it would cross (which is then held at that bound); at a minimiser a held row
// whose multiplier has the wrong sign is released. Accepted only when its KKT conditions hold: every row within
// rounding of its bounds, stationarity M^T (M y - e) + A^T lambda = 0 on the held rows A, and every multiplier
// of the right sign. Returns false (the caller solves the QP) when that does not happen within the iterations.
// The factorisations are one-sided Jacobi SVDs (jacobi_columns): y and lambda are unique, whatever the basis.
bool Cascade::held_rows_step(const MatrixXd& M, const VectorXd& e, const Rows& rows, VectorXd& y,
                             std::vector<signed char>& held) const {
  const int d = static_cast<int>(M.cols());
  const int m = static_cast<int>(rows.G.rows());
  // our choice: 4 + 2 m steps (every row held once and released once, and a margin); the paper's stacks need
  // at most 8 and a QP is cheaper than many more
  const int max_steps = 4 + 2 * m;
  held.assign(m, 0);      // +1 held at hi, -1 held at lo
  std::vector<int> order;  // the held rows, in the order they were taken
  MatrixXd AT, VA, B, V, Q;
  VectorXd sA, s;
  bool at_min = false;
  for (int step = 0; step < max_steps; ++step) {
    const int k = static_cast<int>(order.size());
    AT.resize(d, k);
    for (int j = 0; j < k; ++j) AT.col(j) = rows.G.row(order[j]).transpose();
    Q = AT;
    jacobi_columns(Q, VA, sA);  // A^T = Q diag(sA) VA^T after normalising Q's columns
    if (rank(sA) < k) return false;  // held rows that depend on each other
    for (int j = 0; j < k; ++j) {
      Eigen::Ref<VectorXd> q = Q.col(j);
      q /= sA[j];
      project_out(Q, j, q);
      q /= q.norm();
    }
    if (!at_min) {
      // p = (M P)^+ (e - M y), P the projector on null(A): the minimiser on y + null(A), minimum norm
      B = M.transpose();
      for (Eigen::Index j = 0; j < B.cols(); ++j) project_out(Q, k, B.col(j));
      jacobi_columns(B, V, s);
      const int r = rank(s);
      const VectorXd res = e - M * y;
      VectorXd p = VectorXd::Zero(d);
      for (int j = 0; j < r; ++j) p.noalias() += B.col(j) * (V.col(j).dot(res) / (s[j] * s[j]));
      const VectorXd v = rows.G * y, dv = rows.G * p;
      double alpha = 1.0;
      int block = -1;
      signed char side = 0;
      for (int i = 0; i < m; ++i) {
        if (held[i]) continue;
        double a = 2.0;
        if (dv[i] > 0.0 && v[i] + dv[i] > rows.hi[i]) a = (rows.hi[i] - v[i]) / dv[i];
        else if (dv[i] < 0.0 && v[i] + dv[i] < rows.lo[i]) a = (rows.lo[i] - v[i]) / dv[i];
        else continue;
        a = std::max(a, 0.0);
        if (a < alpha) {
          alpha = a;
          block = i;
          side = dv[i] > 0.0 ? 1 : -1;
        }
      }
      y.noalias() += alpha * p;
      if (block >= 0) {
        held[block] = side;
        order.push_back(block);
        continue;
      }
      at_min = true;
    }
    // multipliers of the held rows: M^T (M y - e) + A^T lambda = 0
    const VectorXd g = M.transpose() * (M * y - e);
    VectorXd lam = VectorXd::Zero(k);
    if (k > 0) lam = -(VA * ((Q.transpose() * g).array() / sA.array()).matrix());
    const double gscale = 1.0 + g.cwiseAbs().maxCoeff() + e.cwiseAbs().maxCoeff();
    if (k > 0 && (g + AT * lam).cwiseAbs().maxCoeff() > 1e-9 * gscale) return false;
    const double lam_tol = 1e-10 * (1.0 + (k > 0 ? lam.cwiseAbs().maxCoeff() : 0.0));
    int worst = -1;
    double worst_val = -lam_tol;
    for (int j = 0; j < k; ++j) {
      const double signed_lam = held[order[j]] > 0 ? lam[j] : -lam[j];  // >= 0 at an optimum
      if (signed_lam < worst_val) {
        worst_val = signed_lam;
        worst = j;
      }
    }
    if (worst < 0) {
      // signs right: the held set's own point if certified (its held rows sit at their bounds to rounding, where
      // long steps leave y's a little off), else y if every row holds to rounding
      VectorXd yh;
      if (k > 0 && held_set_point(M, e, rows, held, yh)) {
        y = yh;
        return true;
      }
      const VectorXd v = rows.G * y;
      for (int i = 0; i < m; ++i)
        if (v[i] > rows.hi[i] + kRound || v[i] < rows.lo[i] - kRound) return false;
      return true;
    }
    held[order[worst]] = 0;
    order.erase(order.begin() + worst);
    at_min = false;
  }
  return false;
}

bool Cascade::held_rows_level(const CascadeState& st, const LevelRows& level, const Key& key, VectorXd& zc) {
  if (level.has_ineq()) return false;  // own inequality rows (slacks): the QP
  Rows rows;
  if (!reduced_rows(st, rows)) return false;
  const int d = st.free_dim();
  MatrixXd M = st.full ? level.JE : MatrixXd(level.JE * st.N);
  VectorXd e = level.bE - level.JE * st.z;
  if (opt.damping != 0.0) {  // damping ||z + N y||^2 as extra least-squares rows
    const double sl = std::sqrt(opt.damping);
    MatrixXd Ma(M.rows() + d, d);
    Ma.topRows(M.rows()) = M;
    Ma.bottomRows(d) = sl * MatrixXd::Identity(d, d);
    VectorXd ea(e.size() + d);
    ea.head(e.size()) = e;
    ea.tail(d) = -sl * (st.full ? st.z : VectorXd(st.N.transpose() * st.z));
    M.swap(Ma);
    e.swap(ea);
  }
  VectorXd y = VectorXd::Zero(d);
  if (opt.active_set) {
    if (!held_solve(key, M, e, rows, y)) return false;
  } else {
    std::vector<signed char> held;
    if (!held_rows_step(M, e, rows, y, held)) return false;
  }
  zc = st.full ? VectorXd(st.z + y) : VectorXd(st.z + st.N * y);
  clip(zc);
  return certify_all(st, zc);
}

}  // namespace uvms_wbc
