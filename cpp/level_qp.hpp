// One ProxSuite dense QP of fixed sizes, kept between calls for warm starts.
//
// The problem data (H, g, C, l, u) live in buffers this object owns; Python writes into them
// through numpy views, so a level's arrays are never stacked into temporaries. Variables
// x = (y, w): d free coordinates and s slacks; the last s inequality rows carry -I on w and H has
// I on the slack block. No equality block, no box (the cascade's levels need neither).
//
// ProxSuite's headers stay out of this header (they dominate the compile time): the solver sits
// behind a pointer to an implementation defined in level_qp.cpp.
#pragma once

#include <Eigen/Core>

#include <memory>

namespace uvms_wbc {

using RowMatrix = Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>;

struct QPInfo {
  int status;          // proxsuite::proxqp::QPSolverOutput as an integer
  long iterations;     // ProxSuite iterations of the last solve
  double primal_residual;
  double dual_residual;
  double duality_gap;
  double objective;
};

/// The most ProxSuite iterations one QP may be given (MAX_ITER_LIMIT of uvms_wbc/solvers/options.py).
constexpr int kMaxIter = 1'000'000;

/// Name of a ProxSuite status integer ("PROXQP_SOLVED", ...).
const char* status_name(int status);
int status_solved();
int status_max_iter();

class LevelQP {
 public:
  LevelQP(int d, int s, int nc, double eps_abs, int max_iter, bool bcl_update);
  ~LevelQP();
  LevelQP(const LevelQP&) = delete;
  LevelQP& operator=(const LevelQP&) = delete;

  /// init (first call) or update, then solve.
  void run();
  /// The primal solution x (d + s) and inequality multipliers z (nc) of the last solve.
  const Eigen::VectorXd& x() const;
  const Eigen::VectorXd& z() const;
  QPInfo info() const;
  /// Does every clearly nonzero multiplier sit on an active bound? (Why the cascade asks: the comment in
  /// QPPool._verdict, uvms_wbc/solvers/qp_pool.py.)
  bool complementary() const;

  const int d, s, nc;
  bool fresh = true;
  // Row-major buffers (ProxSuite's dense layout) of fixed sizes (never reallocated: Python holds views on them).
  RowMatrix H;  // (d + s) x (d + s)
  Eigen::VectorXd g;  // d + s
  RowMatrix C;  // nc x (d + s)
  Eigen::VectorXd l;  // nc
  Eigen::VectorXd u;  // nc

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace uvms_wbc
