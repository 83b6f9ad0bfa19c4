// The warm-started primal active set of the cascade, for the rows that bind: a level's own inequality rows
// (the paper's slacks w as variables of the active set), the rows above that a level's step crosses, and the
// rows above that bind at the final minimum-norm point. Each is min ||M x - e||^2 over rows lo <= G x <= hi;
// the held set certified at the last call of the same (branch, level position) is tried first (its point by
// held_set_point, accepted only on its KKT conditions: every row within rounding of its bounds, stationarity,
// every held row's multiplier of the right sign), then the primal active set from a feasible point
// (held_rows_step, certified the same way), and a QP (qp_pool.cpp) only when neither is certified.
#include <cmath>
#include <vector>

#include "cascade_internal.hpp"
#include "linalg.hpp"

namespace uvms_wbc {

using Eigen::MatrixXd;
using Eigen::VectorXd;

// y: on entry a feasible start for the cold active set, on return the certified minimiser. The held set of the
// last certified call under `key` is tried first when it has as many rows (a stack of the same structure).
bool Cascade::held_solve(const Key& key, const MatrixXd& M, const VectorXd& e, const Rows& rows, VectorXd& y) {
  const Eigen::Index m = rows.G.rows();
  auto it = held_sets_.find(key);
  if (it != held_sets_.end() && static_cast<Eigen::Index>(it->second.size()) == m) {
    VectorXd yh;
    if (held_set_point(M, e, rows, it->second, yh)) {
      y = yh;
      ++active_set_warm;
      return true;
    }
  }
  std::vector<signed char> held;
  if (!held_rows_step(M, e, rows, y, held)) {
    if (it != held_sets_.end()) held_sets_.erase(it);
    return false;
  }
  held_sets_[key] = held;
  return true;
}

// A level with inequality rows, posed as the level QP (qp_pool.cpp, level_qp) over x = (y, w): d free
// coordinates and s slacks, min ||J_E N y - e||^2 + ||w||^2 (+ damping) over the rows above (zero on w) and the
// own rows l - v <= J_I N y - w <= u - v. Feasible start: y = 0 with w the slack of the current point.
bool Cascade::active_set_level(const CascadeState& st, const LevelRows& level, const Key& key, VectorXd& zq) {
  const int d = st.free_dim();
  const int s = static_cast<int>(level.JI.rows());
  const int me = static_cast<int>(level.JE.rows());
  const int nx = d + s;
  const double lam = opt.damping;
  const int md = lam != 0.0 ? d : 0;
  MatrixXd M = MatrixXd::Zero(me + s + md, nx);
  VectorXd e = VectorXd::Zero(me + s + md);
  if (me > 0) {
    if (st.full)
      M.topLeftCorner(me, d) = level.JE;
    else
      M.topLeftCorner(me, d).noalias() = level.JE * st.N;
    e.head(me) = level.bE - level.JE * st.z;
  }
  M.block(me, d, s, s).setIdentity();
  if (md > 0) {  // damping ||z + N y||^2 as extra least-squares rows
    const double sl = std::sqrt(lam);
    M.block(me + s, 0, d, d).diagonal().setConstant(sl);
    e.tail(d) = -sl * (st.full ? st.z : VectorXd(st.N.transpose() * st.z));
  }
  Rows above;
  const int ma = reduced_rows(st, above) ? static_cast<int>(above.G.rows()) : 0;
  Rows rows;
  rows.G = MatrixXd::Zero(ma + s, nx);
  rows.lo.resize(ma + s);
  rows.hi.resize(ma + s);
  if (ma > 0) {
    rows.G.topLeftCorner(ma, d) = above.G;
    rows.lo.head(ma) = above.lo;
    rows.hi.head(ma) = above.hi;
  }
  if (st.full) {
    rows.G.block(ma, 0, s, d) = level.JI;
  } else {
    rows.G.block(ma, 0, s, d).noalias() = level.JI * st.N;
    for (int i = 0; i < s; ++i)  // a row with nothing left free is constant: its slack alone
      if (rows.G.block(ma + i, 0, 1, d).squaredNorm() <= kDeadRow * level.JI.row(i).squaredNorm())
        rows.G.block(ma + i, 0, 1, d).setZero();
  }
  rows.G.block(ma, d, s, s).diagonal().setConstant(-1.0);
  const VectorXd v = level.JI * st.z;
  rows.lo.tail(s) = level.lI - v;
  rows.hi.tail(s) = level.uI - v;
  VectorXd x = VectorXd::Zero(nx);
  x.tail(s) = slack(v, level.lI, level.uI);
  if (!held_solve(key, M, e, rows, x)) return false;
  zq = st.full ? VectorXd(st.z + x.head(d)) : VectorXd(st.z + st.N * x.head(d));
  clip(zq);
  return certify_all(st, zq);
}

// The final level, min ||z + N y||^2 = ||y + N^T z||^2 + const over the rows above, from y = 0.
bool Cascade::active_set_final(const CascadeState& st, const std::string& branch, VectorXd& z) {
  Rows rows;
  if (!reduced_rows(st, rows)) return false;
  const int d = st.free_dim();
  const MatrixXd M = MatrixXd::Identity(d, d);
  const VectorXd e = -(st.full ? st.z : VectorXd(st.N.transpose() * st.z));
  VectorXd y = VectorXd::Zero(d);
  if (!held_solve(Key(branch, -1), M, e, rows, y)) return false;
  z = st.full ? VectorXd(st.z + y) : VectorXd(st.z + st.N * y);
  clip(z);
  return certify_all(st, z);
}

}  // namespace uvms_wbc
