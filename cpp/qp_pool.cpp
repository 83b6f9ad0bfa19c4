// The QP fallback of the cascade: a level's QP in the free coordinates (level_qp), the final minimum-norm QP
// (final_qp), and the pool of warm-started LevelQP workspaces by (branch, level position) with its retry
// policy and verdict (run, verdict): the kept workspace, then a fresh one, then one with ProxSuite's other
// penalty-update rule; a max_iter stop with small residuals is kept as "inaccurate" if nothing better comes.
// The policy is QPPool.run's (uvms_wbc/solvers/qp_pool.py), the QPs those of _level_qp and _final_qp of the
// oracle tests/_python_cascade.py. ProxSuite stays behind LevelQP (level_qp.hpp).
#include <cmath>
#include <memory>
#include <string>

#include "cascade_internal.hpp"
#include "level_qp.hpp"
#include "linalg.hpp"

namespace uvms_wbc {

using Eigen::MatrixXd;
using Eigen::VectorXd;

int Cascade::verdict(const LevelQP& qp, const VectorXd& x, int status) const {
  if (!std::isfinite(x.squaredNorm())) return -1;
  const QPInfo in = qp.info();
  if (status == status_solved()) return (in.iterations > 0 || qp.complementary()) ? LEVEL_SOLVED : -1;
  if (status == status_max_iter() && opt.accept_tol > 0.0) {
    const double tol = opt.accept_tol;
    const bool gap_ok = std::abs(in.duality_gap) <= std::sqrt(tol) * (1.0 + std::abs(in.objective));
    if (in.primal_residual <= tol && in.dual_residual <= tol && gap_ok) return LEVEL_INACCURATE;
  }
  return -1;
}

template <class Fill>
VectorXd Cascade::run(const Key& key, int d, int s, int nc, const Fill& fill, CascadeState& st, int index,
                      int& status_out, long& iters) {
  auto it = ws_.find(key);
  LevelQP* ws = it == ws_.end() ? nullptr : it->second.get();
  const bool warm = ws != nullptr && ws->d == d && ws->s == s && ws->nc == nc;
  const int bcl_modes[3] = {-1, 1, 0};  // -1: the kept (warm) workspace
  const int first = warm ? 0 : 1;
  iters = 0;
  std::unique_ptr<LevelQP> spare_ws;
  VectorXd spare_x;
  bool have_spare = false;
  std::unique_ptr<LevelQP> fresh;
  int status = 0;
  for (int a = first; a < 3; ++a) {
    if (bcl_modes[a] >= 0) {
      fresh = std::make_unique<LevelQP>(d, s, nc, opt.eps_abs, opt.max_iter, bcl_modes[a] == 1);
      ++workspaces_built;
      ws = fresh.get();
    }
    fill(*ws);
    ws->run();
    const QPInfo in = ws->info();
    status = in.status;
    VectorXd x = ws->x();
    ++st.qp_count;
    st.total_iterations += in.iterations;
    iters += in.iterations;
    const int v = verdict(*ws, x, status);
    if (v == LEVEL_SOLVED) {
      if (fresh) ws_[key] = std::move(fresh);
      status_out = LEVEL_SOLVED;
      return x;
    }
    if (v == LEVEL_INACCURATE && !have_spare) {
      have_spare = true;
      spare_x = x;
      if (fresh) spare_ws = std::move(fresh);  // else: the kept workspace is the spare
    }
  }
  if (have_spare) {
    if (spare_ws) ws_[key] = std::move(spare_ws);
    status_out = LEVEL_INACCURATE;
    return spare_x;
  }
  const QPInfo in = ws->info();
  Failure& f = st.failure;
  f.failed = true;
  f.index = index;
  f.branch = key.first;
  f.status = status;
  f.iterations = iters;
  f.attempts = 3 - first;
  f.primal_residual = in.primal_residual;
  f.dual_residual = in.dual_residual;
  ws_.erase(key);
  throw QPFailed{};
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
