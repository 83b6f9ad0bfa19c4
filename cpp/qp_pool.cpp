// The QP fallback of the cascade: a level's QP in the free coordinates (level_qp) and the final minimum-norm QP
// (final_qp), solved on the pool of warm-started workspaces by (branch, level position) with its retry policy
// (qp_pool.hpp, the one implementation; run keeps the state's counts and failure). The QPs are those of
// _level_qp and _final_qp of the oracle tests/_python_cascade.py. ProxSuite stays behind LevelQP (level_qp.hpp).
#include <cmath>
#include <memory>
#include <string>

#include "cascade_internal.hpp"
#include "level_qp.hpp"
#include "linalg.hpp"

namespace uvms_wbc {

static_assert(static_cast<int>(POOL_SOLVED) == LEVEL_SOLVED && static_cast<int>(POOL_INACCURATE) == LEVEL_INACCURATE,
              "the pool's verdicts are the levels' statuses");

using Eigen::MatrixXd;
using Eigen::VectorXd;

template <class Fill>
VectorXd Cascade::run(const Key& key, int d, int s, int nc, const Fill& fill, CascadeState& st, int index,
                      int& status_out, long& iters) {
  const long qps = pool_.qp_count, its = pool_.total_iterations;
  PoolFailure why;
  try {
    VectorXd x = pool_.run(key, d, s, nc, fill, status_out, iters, why);
    st.qp_count += pool_.qp_count - qps;
    st.total_iterations += pool_.total_iterations - its;
    return x;
  } catch (const QPFailed&) {
    st.qp_count += pool_.qp_count - qps;
    st.total_iterations += pool_.total_iterations - its;
    Failure& f = st.failure;
    f.failed = true;
    f.index = index;
    f.branch = key.first;
    f.status = why.status;
    f.iterations = why.iterations;
    f.attempts = why.attempts;
    f.primal_residual = why.primal_residual;
    f.dual_residual = why.dual_residual;
    throw;
  }
}

VectorXd Cascade::level_qp(CascadeState& st, const LevelRows& level, const Key& key, const Svd* dec, int& status,
                           long& iters) {
  const VectorXd& z = st.z;
  const int d = st.free_dim();
  const int s = static_cast<int>(level.JI.rows());
  Rows rows;
  const bool have_rows = reduced_rows(st, rows);
  const int m = have_rows ? static_cast<int>(rows.G.rows()) : 0;
  MatrixXd Hy;
  VectorXd gy;
  const bool have_h = dec != nullptr && dec->rank > 0;
  if (have_h) {
    const int r = dec->rank;
    const MatrixXd Vr = dec->V.leftCols(r) * dec->s.head(r).asDiagonal();  // M^T M = Vr Vr^T
    Hy.noalias() = Vr * Vr.transpose();
    const VectorXd e = level.bE - level.JE * z;
    gy.noalias() = -(Vr * (dec->U.leftCols(r).transpose() * e));
  }
  MatrixXd JN;
  if (s > 0) {
    if (st.full) {
      JN = level.JI;
    } else {
      JN.noalias() = level.JI * st.N;
      for (int i = 0; i < s; ++i)
        if (JN.row(i).squaredNorm() <= kDeadRow * level.JI.row(i).squaredNorm()) JN.row(i).setZero();
    }
  }
  const double lam = opt.damping;
  VectorXd Ntz;
  if (lam != 0.0) Ntz = st.full ? z : VectorXd(st.N.transpose() * z);
  VectorXd vI;
  if (s > 0) vI = level.JI * z;
  auto fill = [&](LevelQP& ws) {
    if (have_h) {
      ws.H.topLeftCorner(d, d) = Hy;
      ws.g.head(d) = gy;
    } else {
      ws.H.topLeftCorner(d, d).setZero();
      ws.g.head(d).setZero();
    }
    if (lam != 0.0) {
      for (int i = 0; i < d; ++i) ws.H(i, i) += lam;
      ws.g.head(d) += lam * Ntz;
    }
    if (have_rows) {
      ws.C.topLeftCorner(m, d) = rows.G;
      ws.l.head(m) = rows.lo;
      ws.u.head(m) = rows.hi;
    }
    if (s > 0) {
      ws.C.block(m, 0, s, d) = JN;
      ws.l.segment(m, s) = level.lI - vI;
      ws.u.segment(m, s) = level.uI - vI;
    }
  };
  const VectorXd x = run(key, d, s, m + s, fill, st, st.depth - 1, status, iters);
  VectorXd out = st.full ? VectorXd(z + x.head(d)) : VectorXd(z + st.N * x.head(d));
  clip(out);
  return out;
}

VectorXd Cascade::final_qp(CascadeState& st, const std::string& branch) {
  const VectorXd& z = st.z;
  const int d = st.free_dim();
  Rows rows;
  const bool have_rows = reduced_rows(st, rows);
  const int m = have_rows ? static_cast<int>(rows.G.rows()) : 0;
  const VectorXd g = st.full ? z : VectorXd(st.N.transpose() * z);
  auto fill = [&](LevelQP& ws) {
    for (int i = 0; i < d; ++i) ws.H(i, i) = 1.0;
    ws.g = g;
    if (have_rows) {
      ws.C = rows.G;
      ws.l = rows.lo;
      ws.u = rows.hi;
    }
  };
  int status = 0;
  long iters = 0;
  const VectorXd x = run(Key(branch, -1), d, 0, m, fill, st, -1, status, iters);
  return st.full ? VectorXd(z + x) : VectorXd(z + st.N * x);
}

}  // namespace uvms_wbc
