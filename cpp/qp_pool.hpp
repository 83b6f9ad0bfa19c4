// The pool of warm-started LevelQP workspaces by key and its retry policy: the one implementation, used by the
// cascade (HWBC, CWBC) and, through the bindings, by the weighted solver (OWBC).
//
// Policy (QPPool::run): solve on the kept workspace of the key if its sizes match; a run that ends in any status
// other than PROXQP_SOLVED (or with a non-finite x) is retried on a fresh workspace, then on one with ProxSuite's
// other penalty-update rule (without a kept workspace: those two only). A run stopped by max_iter with primal and
// dual residuals below accept_tol and a duality gap below sqrt(accept_tol) (1 + |objective|) is kept
// ("inaccurate") if no attempt is solved. When all fail, PoolFailure says how and QPFailed is thrown.
//
// Verdict on a SOLVED status: ProxSuite's residuals do not test complementarity, and a warm start can end at
// once (0 iterations, SOLVED) with the previous multiplier on a row no longer active, returning the old x for new
// data (seen in transitions): such a run counts only if its multipliers are complementary.
// Verdict on MAX_ITER: on degenerate QPs (more active rows than free directions, seen after a few levels with
// active bounds) the multipliers grow like 1/tol and the duality gap stops closing although x has converged;
// small residuals with a loose relative gap are accepted as inaccurate.
#pragma once

#include <Eigen/Core>

#include <cmath>
#include <map>
#include <memory>
#include <string>
#include <utility>

#include "level_qp.hpp"

namespace uvms_wbc {

enum PoolVerdict : int { POOL_FAILED = -1, POOL_SOLVED = 0, POOL_INACCURATE = 1 };

/// How the last attempts of a failed run ended.
struct PoolFailure {
  int status = 0;  // ProxSuite status of the last attempt
  long iterations = 0;
  int attempts = 0;
  double primal_residual = 0.0, dual_residual = 0.0;
};

/// Thrown by QPPool::run when every attempt failed (the PoolFailure it was given says how).
struct QPFailed {};

class QPPool {
 public:
  using Key = std::pair<std::string, int>;

  QPPool(double eps_abs, int max_iter, double accept_tol)
      : eps_abs_(eps_abs), max_iter_(max_iter), accept_tol_(accept_tol) {}
  QPPool(const QPPool&) = delete;
  QPPool& operator=(const QPPool&) = delete;

  /// Fill (fill(LevelQP&)) and solve the workspace of `key` (sizes d, s, nc) under the policy above; x (d + s),
  /// `verdict` POOL_SOLVED or POOL_INACCURATE, `iters` over the attempts; qp_count and total_iterations count
  /// every attempt. On failure: `failure` filled, the key's workspace dropped, QPFailed thrown.
  template <class Fill>
  Eigen::VectorXd run(const Key& key, int d, int s, int nc, const Fill& fill, int& verdict_out, long& iters,
                      PoolFailure& failure);

  /// POOL_SOLVED, POOL_INACCURATE or POOL_FAILED for a finished run of `qp` with answer x and `status`.
  int verdict(const LevelQP& qp, const Eigen::VectorXd& x, int status) const;

  void clear() { ws_.clear(); }
  int size() const { return static_cast<int>(ws_.size()); }
  double eps_abs() const { return eps_abs_; }
  int max_iter() const { return max_iter_; }
  double accept_tol() const { return accept_tol_; }

  long workspaces_built = 0;  // ProxSuite QPs built (init calls) since construction
  long qp_count = 0;          // attempts since construction
  long total_iterations = 0;  // ProxSuite iterations since construction

 private:
  double eps_abs_;
  int max_iter_;
  double accept_tol_;
  std::map<Key, std::unique_ptr<LevelQP>> ws_;
};

inline int QPPool::verdict(const LevelQP& qp, const Eigen::VectorXd& x, int status) const {
  if (!std::isfinite(x.squaredNorm())) return POOL_FAILED;
  const QPInfo in = qp.info();
  if (status == status_solved()) return (in.iterations > 0 || qp.complementary()) ? POOL_SOLVED : POOL_FAILED;
  if (status == status_max_iter() && accept_tol_ > 0.0) {
    const double tol = accept_tol_;
    const bool gap_ok = std::abs(in.duality_gap) <= std::sqrt(tol) * (1.0 + std::abs(in.objective));
    if (in.primal_residual <= tol && in.dual_residual <= tol && gap_ok) return POOL_INACCURATE;
  }
  return POOL_FAILED;
}

template <class Fill>
Eigen::VectorXd QPPool::run(const Key& key, int d, int s, int nc, const Fill& fill, int& verdict_out, long& iters,
                            PoolFailure& failure) {
  auto it = ws_.find(key);
  LevelQP* ws = it == ws_.end() ? nullptr : it->second.get();
  const bool warm = ws != nullptr && ws->d == d && ws->s == s && ws->nc == nc;
  const int bcl_modes[3] = {-1, 1, 0};  // -1: the kept (warm) workspace
  const int first = warm ? 0 : 1;
  iters = 0;
  std::unique_ptr<LevelQP> spare_ws;
  Eigen::VectorXd spare_x;
  bool have_spare = false;
  std::unique_ptr<LevelQP> fresh;
  int status = 0;
  for (int a = first; a < 3; ++a) {
    if (bcl_modes[a] >= 0) {
      fresh = std::make_unique<LevelQP>(d, s, nc, eps_abs_, max_iter_, bcl_modes[a] == 1);
      ++workspaces_built;
      ws = fresh.get();
    }
    fill(*ws);
    ws->run();
    const QPInfo in = ws->info();
    status = in.status;
    Eigen::VectorXd x = ws->x();
    ++qp_count;
    total_iterations += in.iterations;
    iters += in.iterations;
    const int v = verdict(*ws, x, status);
    if (v == POOL_SOLVED) {
      if (fresh) ws_[key] = std::move(fresh);
      verdict_out = POOL_SOLVED;
      return x;
    }
    if (v == POOL_INACCURATE && !have_spare) {
      have_spare = true;
      spare_x = x;
      if (fresh) spare_ws = std::move(fresh);  // else: the kept workspace is the spare
    }
  }
  if (have_spare) {
    if (spare_ws) ws_[key] = std::move(spare_ws);
    verdict_out = POOL_INACCURATE;
    return spare_x;
  }
  const QPInfo in = ws->info();
  failure.status = status;
  failure.iterations = iters;
  failure.attempts = 3 - first;
  failure.primal_residual = in.primal_residual;
  failure.dual_residual = in.dual_residual;
  ws_.erase(key);
  throw QPFailed{};
}

}  // namespace uvms_wbc
