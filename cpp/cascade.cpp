// The cascade of cascade.hpp: construction, the certificates on the rows above, one level at a time (push), the
// final minimum-norm level (finish), and a call's orchestration (advance, advance_levels: the whole chain first,
// then the level-by-level pass). The other parts: linalg.cpp (the linear algebra), chain.cpp (the whole-chain
// closed form), held_rows.cpp (the held-rows active set), qp_pool.cpp (the QPs and their retry policy). The
// C++ implements the algorithm of the test oracle tests/_python_cascade.py (PythonHierarchicalSolver), routine
// by routine (chain.cpp and held_rows.cpp say where they factor differently); the formulation and its choices
// are documented in uvms_wbc/solvers/hierarchical.py's module docstring. No ProxSuite header here.
#include "cascade.hpp"

#include <algorithm>
#include <cmath>
#include <cstddef>
#include <stdexcept>

#include "cascade_internal.hpp"
#include "level_residual.hpp"
#include "linalg.hpp"

namespace uvms_wbc {

using Eigen::MatrixXd;
using Eigen::VectorXd;

void LevelRows::assign(const double* J, const double* lower, const double* upper, int m_, int n) {
  m = m_;
  int me = 0;
  for (int i = 0; i < m; ++i) me += lower[i] == upper[i] ? 1 : 0;
  const int mi = m - me;
  JE.resize(me, n);
  bE.resize(me);
  JI.resize(mi, n);
  lI.resize(mi);
  uI.resize(mi);
  int e = 0, q = 0;
  for (int i = 0; i < m; ++i) {
    const double* row = J + static_cast<std::ptrdiff_t>(i) * n;
    if (lower[i] == upper[i]) {
      for (int j = 0; j < n; ++j) JE(e, j) = row[j];
      bE[e++] = lower[i];
    } else {
      for (int j = 0; j < n; ++j) JI(q, j) = row[j];
      lI[q] = lower[i];
      uI[q++] = upper[i];
    }
  }
}

Cascade::Cascade(int n_, const VectorXd& lb, const VectorXd& ub, bool has_bounds, const CascadeOptions& o)
    : n(n_), opt(o), has_bounds_(has_bounds), pool_(o.eps_abs, o.max_iter, o.accept_tol) {
  z0_ = VectorXd::Zero(n);
  if (has_bounds_) {
    lb_ = lb;
    ub_ = ub;
    z0_ = z0_.cwiseMax(lb_).cwiseMin(ub_);
    lbt_ = lb_.array() - opt.feasibility_tol;
    ubt_ = ub_.array() + opt.feasibility_tol;
    for (int i = 0; i < n; ++i)
      if (std::isfinite(lb_[i]) || std::isfinite(ub_[i])) bounded_.push_back(i);
  }
}

Cascade::~Cascade() = default;

CascadeState Cascade::begin() const {
  CascadeState st;
  st.n = n;
  st.z = z0_;
  st.C.resize(0, n);
  return st;
}

void Cascade::reset() {
  pool_.clear();
  chain_failed_.clear();
  held_sets_.clear();
}

int Cascade::rank(const VectorXd& s) const {
  if (s.size() == 0) return 0;
  const double thr = opt.rank_tol * std::max(1.0, s[0]);
  int r = 0;
  for (Eigen::Index i = 0; i < s.size(); ++i) {
    if (s[i] <= thr) break;
    ++r;
  }
  return r;
}

void Cascade::clip(VectorXd& z) const {
  if (has_bounds_) z = z.cwiseMax(lb_).cwiseMin(ub_);
}

bool Cascade::certify_all(const CascadeState& st, const VectorXd& zc) const {
  if (st.C.rows() > 0) {
    const VectorXd v = st.C * zc;
    for (Eigen::Index i = 0; i < v.size(); ++i)
      if (v[i] < st.cl[i] - kRound || v[i] > st.cu[i] + kRound) return false;
  }
  if (has_bounds_) {
    for (int i = 0; i < n; ++i)
      if (zc[i] < lbt_[i] || zc[i] > ubt_[i]) return false;
  }
  return true;
}

bool Cascade::certify(const CascadeState& st, const VectorXd& zc, const LevelRows& level, bool moved) const {
  if (level.has_ineq()) {
    const double tol = opt.feasibility_tol;
    const VectorXd v = level.JI * zc;
    for (Eigen::Index i = 0; i < v.size(); ++i)
      if (v[i] < level.lI[i] - tol || v[i] > level.uI[i] + tol) return false;
  }
  return !moved || certify_all(st, zc);
}

void Cascade::append_rows(CascadeState& st, const MatrixXd& J, const VectorXd& lo, const VectorXd& hi) const {
  append(st.C, J);
  append(st.cl, lo);
  append(st.cu, hi);
  append(st.csq, VectorXd(J.rowwise().squaredNorm()));
}

void Cascade::push(CascadeState& st, const LevelRows& level, const std::string& branch, const Svd* entry) {
  const Key key(branch, st.depth);
  st.depth += 1;
  if (level.m == 0) {
    st.methods.push_back(METHOD_EMPTY);
    st.statuses.push_back(LEVEL_SOLVED);
    st.iters.push_back(0);
    return;
  }
  const bool free = st.full || st.N.cols() > 0;
  int rk = 0;
  MatrixXd N_out;
  Svd local;
  const Svd* dec = nullptr;
  VectorXd zc = st.z;
  bool moved = false;
  if (level.has_eq() && free) {
    if (entry != nullptr && entry->valid) {
      dec = entry;
    } else {
      full_svd(st.full ? level.JE : MatrixXd(level.JE * st.N), local.U, local.s, local.V);
      local.rank = rank(local.s);
      local.NV = st.full ? local.V : MatrixXd(st.N * local.V);
      local.valid = true;
      dec = &local;
    }
    rk = dec->rank;
    N_out = dec->NV.rightCols(dec->NV.cols() - rk);
    if (opt.closed_form) {
      zc = st.z + ls_increment(dec->U, dec->s, dec->NV, rk, level.bE - level.JE * st.z, st.z, opt.damping);
      moved = true;
    }
  }
  const double tol = opt.feasibility_tol;
  if (!free || (opt.closed_form && certify(st, zc, level, moved))) {
    // certified closed-form step (or nothing left free: the level only reads its residual)
    st.z = zc;
    st.methods.push_back(METHOD_CLOSED_FORM);
    st.statuses.push_back(LEVEL_SOLVED);
    st.iters.push_back(0);
    if (level.has_ineq()) {
      const VectorXd w = slack(level.JI * zc, level.lI, level.uI);
      append_rows(st, level.JI, VectorXd((level.lI + w).array() - tol), VectorXd((level.uI + w).array() + tol));
    }
  } else if (opt.closed_form && dec != nullptr && !level.has_ineq() && held_rows_level(st, level, key, zc)) {
    // closed form with the binding rows above held (the level has equality rows only)
    st.z = zc;
    st.methods.push_back(METHOD_CLOSED_FORM);
    st.statuses.push_back(LEVEL_SOLVED);
    st.iters.push_back(0);
    ++held_;
  } else {
    int status = LEVEL_SOLVED;
    long iters = 0;
    VectorXd zq;
    if (opt.closed_form && opt.active_set && level.has_ineq() && active_set_level(st, level, key, zq)) {
      st.methods.push_back(METHOD_CLOSED_FORM);  // no QP: the active set's KKT point
      ++active_;
    } else {
      zq = level_qp(st, level, key, dec, status, iters);
      st.methods.push_back(METHOD_QP);
    }
    st.z = zq;
    st.statuses.push_back(status);
    st.iters.push_back(iters);
    if (level.has_ineq()) {
      const VectorXd w = slack(level.JI * zq, level.lI, level.uI);
      const Eigen::Index s = w.size();
      std::vector<char> keep(s), viol(s);
      int nviol = 0;
      for (Eigen::Index i = 0; i < s; ++i) {
        viol[i] = std::abs(w[i]) > opt.violation_tol;
        keep[i] = !viol[i];
        nviol += viol[i] ? 1 : 0;
      }
      const VectorXd lo = (level.lI + w).array() - tol, hi = (level.uI + w).array() + tol;
      if (nviol == 0) {
        append_rows(st, level.JI, lo, hi);
      } else if (nviol < s) {
        append_rows(st, select_rows(level.JI, keep), select(lo, keep), select(hi, keep));
      }
      if (nviol > 0) {
        // A violated row sits at bound + w* at every optimal point: freeze its direction
        MatrixXd R(level.JE.rows() + nviol, n);
        R.topRows(level.JE.rows()) = level.JE;
        R.bottomRows(nviol) = select_rows(level.JI, viol);
        MatrixXd U, V;
        VectorXd sv;
        full_svd(st.full ? R : MatrixXd(R * st.N), U, sv, V);
        rk = rank(sv);
        const MatrixXd NV = st.full ? V : MatrixXd(st.N * V);
        N_out = NV.rightCols(NV.cols() - rk);
      }
    }
  }
  if (rk > 0) {
    st.N.swap(N_out);
    st.full = false;
  }
}

void Cascade::finish(CascadeState& st, const std::string& branch) {
  VectorXd z;
  if (!st.full && st.N.cols() == 0) {
    z = st.z;  // nothing left free
  } else {
    const VectorXd zc = st.full ? VectorXd(VectorXd::Zero(n)) : VectorXd(st.z - st.N * (st.N.transpose() * st.z));
    if (opt.closed_form && certify_all(st, zc)) {
      z = zc;
    } else if (opt.closed_form && opt.active_set && active_set_final(st, branch, z)) {
      ++active_;  // the rows above that bind at the minimum-norm point held, no QP
    } else {
      z = final_qp(st, branch);
    }
  }
  clip(z);
  st.z = z;
}

namespace {

// ||w|| of a level at z by the one kernel (level_residual.hpp), block by block: the equality rows (lower = upper
// = b_E: w = J_E z - b_E), then the inequality rows' slack.
double residual_norm(const LevelRows& lev, const VectorXd& z) {
  const long n = static_cast<long>(z.size());
  double sq = 0.0;
  if (lev.has_eq()) sq += level_residual_squares(lev.JE, lev.bE, lev.bE, z, static_cast<long>(lev.JE.rows()), n);
  if (lev.has_ineq()) sq += level_residual_squares(lev.JI, lev.lI, lev.uI, z, static_cast<long>(lev.JI.rows()), n);
  return std::sqrt(sq);
}

}  // namespace

void CascadeState::resolve_basis() {
  if (!basis_pending) return;
  N = complement(W);
  W.resize(0, 0);
  basis_pending = false;
}

CascadeState Cascade::advance(const CascadeState& st_in, const std::vector<LevelRows>& levels, size_t count,
                              const std::string& branch, bool minimum_norm) {
  if (st_in.n != n || st_in.z.size() != n)
    throw std::invalid_argument("cascade: the state was begun by a solver of another n");
  CascadeState resolved;
  if (st_in.basis_pending) {
    resolved = st_in;
    resolved.resolve_basis();
  }
  const CascadeState& st = st_in.basis_pending ? resolved : st_in;
  CascadeState out = advance_levels(st, levels, count, branch, minimum_norm);
  out.top_residual = count > 0 && !out.failure.failed ? residual_norm(levels[0], out.z) : -1.0;
  return out;
}

CascadeState Cascade::advance_levels(const CascadeState& st, const std::vector<LevelRows>& levels, size_t count,
                                     const std::string& branch, bool minimum_norm) {
  std::vector<Svd> cache;
  const Key ck(branch, st.depth);
  auto it = chain_failed_.find(ck);
  const bool skip = it != chain_failed_.end() && it->second;
  bool have_cache = false;
  if (opt.closed_form && !skip) {
    CascadeState out;
    if (chain(st, levels, count, minimum_norm, cache, out)) return out;
    have_cache = !cache.empty();
  }
  CascadeState nw = st;
  const long qps = nw.qp_count;
  held_ = 0;
  active_ = 0;
  try {
    // the chain's SVDs hold while the level pass keeps the chain's free subspace
    bool on_chain = have_cache;
    for (size_t k = 0; k < count; ++k) {
      const Svd* entry = on_chain ? &cache[k] : nullptr;
      const Eigen::Index cols_before = nw.full ? -1 : nw.N.cols();
      push(nw, levels[k], branch, entry);
      if (on_chain) {
        // the chain moved N only through its SVD; a frozen violated row (a QP level) moves it elsewhere
        const Svd& e = cache[k];
        const Eigen::Index expect = e.valid && e.rank > 0 ? e.NV.cols() - e.rank : cols_before;
        const Eigen::Index now = nw.full ? -1 : nw.N.cols();
        if (now != expect || (nw.methods.back() == METHOD_QP && levels[k].has_ineq())) on_chain = false;
      }
    }
    if (minimum_norm) finish(nw, branch);
  } catch (const QPFailed&) {
    return nw;
  }
  // While inequality rows bind, the whole-chain attempt fails every step: skip it until a level-by-level
  // pass gets through without a QP again (each level is still certified). Our choice: a pass that needed held
  // rows only does not skip the next attempt: rows crossed by a level's own step often do not bind at the
  // answer (the chain then certifies it at a quarter of the pass's cost), and a failed attempt costs ~2 us.
  // A level whose own inequality rows the active set had to solve (they bind at its answer) fails the chain the
  // same way while they bind: skipped too.
  chain_failed_[ck] = nw.qp_count > qps || active_ > 0;
  held_rows_accepted += held_;
  active_set_accepted += active_;
  return nw;
}

}  // namespace uvms_wbc
