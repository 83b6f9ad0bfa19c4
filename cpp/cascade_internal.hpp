// What the cascade's translation units share and the bindings need not see: the cascade's numerical
// thresholds, the two working types Cascade declares (a level's SVD in the free coordinates, the rows above a
// level in the free coordinates) and the exception that unwinds a cascade whose QP failed. Eigen only.
#pragma once

#include <Eigen/Core>

#include "cascade.hpp"

namespace uvms_wbc {

// A row whose squared norm in the free coordinates is below this times its full squared norm is constant.
constexpr double kDeadRow = 1e-18;
// Rows whose directions in the free coordinates have |cos| above this are one constraint.
constexpr double kParallelCos = 1.0 - 1e-13;
// Rounding allowance (in the rows' units) on the relaxed rows above (already widened by feasibility_tol): a row
// held at its bound by a closed-form step sits there to rounding, and the next step must not read that as a
// violation.
constexpr double kRound = 1e-12;

// One SVD of a level's equality rows in the free coordinates (J_E N = U diag(s) V^T), as the chain and the
// level pass share it.
struct Cascade::Svd {
  bool valid = false;
  Eigen::MatrixXd U;
  Eigen::VectorXd s;
  Eigen::MatrixXd V;   // d x d (V, not V^T)
  int rank = 0;
  Eigen::MatrixXd NV;  // N V (n x d)
};

// Rows lo <= G y <= hi on the free coordinates y (zeta = z + N y), bounds relative to the current point.
struct Cascade::Rows {
  Eigen::MatrixXd G;
  Eigen::VectorXd lo, hi;
};

// A cascade whose QP failed unwinds with QPFailed (qp_pool.hpp; the state's failure carries the details), thrown
// by Cascade::run, caught by Cascade::advance_levels.

}  // namespace uvms_wbc
