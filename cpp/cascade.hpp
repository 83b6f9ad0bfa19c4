// The strict-priority cascade (HWBC, paper Algorithm 1) in one call: null spaces, the certified closed-form
// path, the warm-started level QPs (LevelQP, pooled by qp_pool.hpp with its retry policy) as the fallback, and the per-level log the
// Python side reports. The formulation is the one uvms_wbc/solvers/hierarchical.py's module docstring
// documents. Sources: cascade.cpp (orchestration), chain.cpp, held_rows.cpp, active_set.cpp, qp_pool.cpp, linalg.cpp.
//
// A CascadeState is a value: copying it branches a cascade (the CWBC transition steps solve several stacks
// below one shared, solved prefix). ProxSuite's headers stay out of this header (see level_qp.hpp).
#pragma once

#include <Eigen/Core>

#include <map>
#include <memory>
#include <string>
#include <utility>
#include <vector>

#include "level_qp.hpp"
#include "qp_pool.hpp"

namespace uvms_wbc {

enum Method : int { METHOD_CLOSED_FORM = 0, METHOD_EMPTY = 1, METHOD_QP = 2 };
enum Status : int { LEVEL_SOLVED = 0, LEVEL_INACCURATE = 1 };

/// One level's rows split into the equality block (J_E zeta = b_E) and the inequality block
/// (l_I <= J_I zeta <= u_I); buffers owned here, refilled in place every call.
struct LevelRows {
  int m = 0;  // all rows
  Eigen::MatrixXd JE, JI;
  Eigen::VectorXd bE, lI, uI;
  bool has_eq() const { return JE.rows() > 0; }
  bool has_ineq() const { return JI.rows() > 0; }
  /// Split rows lower <= J zeta <= upper (J row-major m x n) into the two blocks.
  void assign(const double* J, const double* lower, const double* upper, int m, int n);
};

/// Why a cascade stopped: the QP of level `index` (-1: the final minimum-norm level) failed.
struct Failure {
  bool failed = false;
  int index = -1;
  std::string branch;
  int status = 0;  // ProxSuite status of the last attempt
  long iterations = 0;
  int attempts = 0;
  double primal_residual = 0.0, dual_residual = 0.0;
};

/// What the levels solved so far leave: the current point z, an orthonormal basis N of the directions still
/// free (full = all of R^n), and the inequality rows C with relaxed bounds [cl, cu]; one log entry per level.
struct CascadeState {
  int n = -1;  // the variables of the Cascade that began it (Cascade::advance refuses a state of another n)
  Eigen::VectorXd z;
  bool full = true;
  Eigen::MatrixXd N;  // n x d when !full
  Eigen::MatrixXd C;  // rows so far
  Eigen::VectorXd cl, cu, csq;
  int depth = 0;
  std::vector<int> methods, statuses;
  std::vector<long> iters;
  long total_iterations = 0;
  long qp_count = 0;
  double top_residual = -1.0;  // ||w|| of the first level of the last advance at the returned z (-1: no level)
  Failure failure;
  // A minimum-norm chain leaves the frozen directions W (n x k, orthonormal) instead of N; N = their complement
  // is built from W (resolve_basis) only if the state is advanced again.
  Eigen::MatrixXd W;
  bool basis_pending = false;
  void resolve_basis();
  int free_dim() const {
    if (full) return static_cast<int>(z.size());
    return basis_pending ? static_cast<int>(z.size() - W.cols()) : static_cast<int>(N.cols());
  }
};

/// The cascade's settings (HierarchicalSolver's keyword arguments). Tolerances on rows are in the rows' units
/// (for the paper's velocity tasks m/s or rad/s, as zeta = [v1; v2; qdot]).
struct CascadeOptions {
  double damping = 0.0;            // lambda >= 0: lambda ||zeta||^2 added to every level's objective (0: exact)
  bool closed_form = true;         // try the certified closed-form paths before a QP
  double eps_abs = 1e-9;           // ProxSuite's absolute tolerance on a QP's residuals
  int max_iter = 200;              // ProxSuite's iteration limit per QP attempt
  double accept_tol = 1e-6;        // a max_iter stop is kept ("inaccurate") below this primal/dual residual
  double feasibility_tol = 1e-8;   // widening of the rows above and the bounds; the certificates' tolerance
  double rank_tol = 1e-9;          // singular values <= rank_tol * max(1, s_max) fix no direction (relative)
  double violation_tol = 1e-7;     // an inequality row with |w*| above this is frozen as an equality
  bool active_set = true;          // binding rows by the warm-started primal active set before a QP (closed_form)
};

class Cascade {
 public:
  /// n variables; bounds lb <= zeta <= ub (+-inf allowed; has_bounds = false: none).
  Cascade(int n, const Eigen::VectorXd& lb, const Eigen::VectorXd& ub, bool has_bounds, const CascadeOptions& opt);
  ~Cascade();
  Cascade(const Cascade&) = delete;
  Cascade& operator=(const Cascade&) = delete;

  /// S_0: the variable box, its minimum-norm point.
  CascadeState begin() const;
  /// Solve `levels` below `st` (left as is) on the warm-started QPs of `branch`; with minimum_norm the final
  /// minimum-norm level too. A failed QP leaves failure.failed set in the returned state.
  /// `count` levels of `levels` (the first ones) are used. A state that another Cascade's begin() made (another
  /// n) is refused (std::invalid_argument).
  CascadeState advance(const CascadeState& st, const std::vector<LevelRows>& levels, size_t count,
                       const std::string& branch, bool minimum_norm);
  void reset();
  int workspace_count() const { return pool_.size(); }
  long workspaces_built() const { return pool_.workspaces_built; }
  long held_rows_accepted = 0;  // levels solved in closed form with binding rows held, since construction
  long active_set_accepted = 0;  // levels (own inequality rows) and final levels solved by the active set
  long active_set_warm = 0;      // of the active-set solves, those certified on the held set of the last call
  std::vector<LevelRows> buffers;  // the levels of the current call (the bindings fill them in place)

  const int n;
  const CascadeOptions opt;

 private:
  struct Svd;
  struct Rows;
  using Key = std::pair<std::string, int>;  // (branch, level position); -1 the final level

  // cascade.cpp: the orchestration, one level at a time, the final level, the certificates
  CascadeState advance_levels(const CascadeState& st, const std::vector<LevelRows>& levels, size_t count,
                              const std::string& branch, bool minimum_norm);
  void push(CascadeState& st, const LevelRows& level, const std::string& branch, const Svd* entry);
  void finish(CascadeState& st, const std::string& branch);
  bool certify(const CascadeState& st, const Eigen::VectorXd& zc, const LevelRows& level, bool moved) const;
  bool certify_all(const CascadeState& st, const Eigen::VectorXd& zc) const;
  void append_rows(CascadeState& st, const Eigen::MatrixXd& J, const Eigen::VectorXd& lo,
                   const Eigen::VectorXd& hi) const;
  void clip(Eigen::VectorXd& z) const;
  int rank(const Eigen::VectorXd& s) const;
  // chain.cpp: the whole-chain closed form
  void chain_fast(const CascadeState& st, const std::vector<LevelRows>& levels, size_t count, Eigen::VectorXd& z,
                  Eigen::MatrixXd& W) const;
  bool chain(const CascadeState& st, const std::vector<LevelRows>& levels, size_t count, bool minimum_norm,
             std::vector<Svd>& cache, CascadeState& out) const;
  // held_rows.cpp: the rows above in the free coordinates, the held-rows active set
  bool reduced_rows(const CascadeState& st, Rows& out) const;
  bool held_set_point_svd(const Eigen::MatrixXd& M, const Eigen::VectorXd& e, const Rows& rows,
                          const std::vector<signed char>& held, Eigen::VectorXd& y) const;
  bool held_set_point(const Eigen::MatrixXd& M, const Eigen::VectorXd& e, const Rows& rows,
                      const std::vector<signed char>& held, Eigen::VectorXd& y) const;
  bool held_rows_step(const Eigen::MatrixXd& M, const Eigen::VectorXd& e, const Rows& rows, Eigen::VectorXd& y,
                      std::vector<signed char>& held) const;
  bool held_rows_level(const CascadeState& st, const LevelRows& level, const Key& key, Eigen::VectorXd& zc);
  // active_set.cpp: the warm-started active set (the held set of the last call tried first), a level's own
  // inequality rows as rows of the active set (slacks as variables), the final minimum-norm level's
  bool held_solve(const Key& key, const Eigen::MatrixXd& M, const Eigen::VectorXd& e, const Rows& rows,
                  Eigen::VectorXd& y);
  bool active_set_level(const CascadeState& st, const LevelRows& level, const Key& key, Eigen::VectorXd& zq);
  bool active_set_final(const CascadeState& st, const std::string& branch, Eigen::VectorXd& z);
  // qp_pool.cpp: the level and final QPs on the workspace pool (qp_pool.hpp: the pool and its retry policy)
  Eigen::VectorXd level_qp(CascadeState& st, const LevelRows& level, const Key& key, const Svd* dec, int& status,
                           long& iters);
  Eigen::VectorXd final_qp(CascadeState& st, const std::string& branch);
  template <class Fill>
  Eigen::VectorXd run(const Key& key, int d, int s, int nc, const Fill& fill, CascadeState& st, int index,
                      int& status, long& iters);

  bool has_bounds_;
  Eigen::VectorXd lb_, ub_, lbt_, ubt_, z0_;
  std::vector<int> bounded_;
  QPPool pool_;
  std::map<Key, bool> chain_failed_;
  std::map<Key, std::vector<signed char>> held_sets_;  // the certified held set of the last call, by key
  long held_ = 0;  // levels (and final levels) certified with held rows in this call
  long active_ = 0;  // levels and final levels solved by the active set in this call
};

}  // namespace uvms_wbc
