// The whole-chain closed form of the cascade: every level's equality rows as one chain of least-squares steps
// (chain), certified at once when its end point meets every inequality row and bound; undamped and ending in
// the minimum-norm point, the chain runs on one-sided Jacobi factorisations of the projected rows (chain_fast).
// The SVD path mirrors _chain of the oracle tests/_python_cascade.py; the fast path gives its points to rounding.
#include <vector>

#include "cascade_internal.hpp"
#include "linalg.hpp"

namespace uvms_wbc {

using Eigen::MatrixXd;
using Eigen::VectorXd;

// The chain of equality relaxations ending in the minimum-norm point, undamped, without a full SVD per level:
// the frozen directions are kept as orthonormal columns W (the complement of N); a level's rows projected on
// the free space, P J^T = J^T - W W^T J^T (twice, for orthogonality), get a one-sided Jacobi SVD. Its singular
// values are those of J N (the SVD path's) to rounding, so the rank decisions are the same; the step is the same
// minimum-norm least-squares step and the end point the same minimum-norm point, to rounding. The new frozen
// directions are orthogonalised against W once more. What stays free is left as W (st.W, basis_pending): a
// minimum-norm advance's state hands no basis to a QP, and one is built from W if the state is advanced again.
// A chain that fails hands nothing to the level pass (which factors its levels itself, as the SVD path's cache
// would have).
void Cascade::chain_fast(const CascadeState& st, const std::vector<LevelRows>& levels, size_t count, VectorXd& z,
                         MatrixXd& W) const {
  z = st.z;
  Eigen::Index k = 0;
  W.resize(n, n);
  if (!st.full) {
    const MatrixXd F = complement(st.N);
    k = F.cols();
    W.leftCols(k) = F;
  }
  MatrixXd B, V;
  VectorXd s;
  for (size_t lv = 0; lv < count; ++lv) {
    const LevelRows& lev = levels[lv];
    if (!lev.has_eq() || k == n) continue;
    B = lev.JE.transpose();
    for (Eigen::Index j = 0; j < B.cols(); ++j) project_out(W, k, B.col(j));
    jacobi_columns(B, V, s);
    const int r = rank(s);
    if (r == 0) continue;
    const VectorXd e = lev.bE - lev.JE * z;
    for (int j = 0; j < r; ++j) {
      // left singular vector u_j = B v_j / s_j: the step's component along it is (v_j . e) / s_j
      VectorXd u = B.col(j) / s[j];
      z.noalias() += u * (V.col(j).dot(e) / s[j]);
      if (k < n) {
        project_out(W, k, u);
        W.col(k++) = u / u.norm();
      }
    }
  }
  W.conservativeResize(n, k);
  z = W * (W.transpose() * z);  // the minimum-norm point of z + span(N): its frozen part
}

bool Cascade::chain(const CascadeState& st, const std::vector<LevelRows>& levels, size_t count, bool minimum_norm,
                    std::vector<Svd>& cache, CascadeState& out) const {
  VectorXd z = st.z;
  bool full = st.full;
  MatrixXd N = st.N;
  const bool fast = minimum_norm && opt.damping == 0.0;
  MatrixXd W;
  if (fast) {
    chain_fast(st, levels, count, z, W);
    full = W.cols() == 0;
  } else {
    cache.assign(count, Svd());
  }
  for (size_t k = 0; k < count && !fast; ++k) {
    const LevelRows& lev = levels[k];
    if (lev.has_eq() && (full || N.cols() > 0)) {
      Svd& e = cache[k];
      e.valid = true;
      full_svd(full ? lev.JE : MatrixXd(lev.JE * N), e.U, e.s, e.V);
      e.rank = rank(e.s);
      e.NV = full ? e.V : MatrixXd(N * e.V);
      z += ls_increment(e.U, e.s, e.NV, e.rank, lev.bE - lev.JE * z, z, opt.damping);
      if (e.rank > 0) {
        N = e.NV.rightCols(e.NV.cols() - e.rank);
        full = false;
      }
    }
  }
  if (minimum_norm && !fast) {
    if (full)
      z.setZero();
    else if (N.cols() > 0)
      z -= N * (N.transpose() * z);
  }
  if (!certify_all(st, z)) return false;
  const double tol = opt.feasibility_tol;
  for (size_t k = 0; k < count; ++k) {
    const LevelRows& lev = levels[k];
    if (!lev.has_ineq()) continue;
    const VectorXd v = lev.JI * z;
    for (Eigen::Index i = 0; i < v.size(); ++i)
      if (v[i] < lev.lI[i] - tol || v[i] > lev.uI[i] + tol) return false;
  }
  out = st;
  if (minimum_norm) clip(z);
  out.z = z;
  out.full = full;
  if (fast && !full) {
    out.W.swap(W);
    out.N.resize(0, 0);
    out.basis_pending = true;
  } else {
    out.N = N;
  }
  out.depth += static_cast<int>(count);
  for (size_t k = 0; k < count; ++k) {
    const LevelRows& lev = levels[k];
    out.methods.push_back(lev.m ? METHOD_CLOSED_FORM : METHOD_EMPTY);
    out.statuses.push_back(LEVEL_SOLVED);
    out.iters.push_back(0);
  }
  for (size_t k = 0; k < count; ++k)
    if (levels[k].has_ineq())
      append_rows(out, levels[k].JI, VectorXd(levels[k].lI.array() - tol), VectorXd(levels[k].uI.array() + tol));
  return true;
}

}  // namespace uvms_wbc
