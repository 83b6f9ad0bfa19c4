// The residual of one priority level, ||w|| with w = J zeta - clip(J zeta, lower, upper) (the paper's slack, in
// the rows' units: m/s or rad/s for velocity tasks): the one implementation, used by the cascade
// (cpp/cascade.cpp), by _core.level_residual_norm (Level.residual_norm) and by _sim.level_residuals (the run
// record). Header-only so that both compiled modules include it.
//
// The arithmetic is fixed: each row's product summed from column 0 up, clip as min(max(v, lower), upper), the
// squares summed from row 0 up, one square root. An infinite bound clips nothing (min(max(v, -inf), +inf) = v);
// an equality row (lower = upper = b) gives w = v - b exactly. Each module compiles it with its own flags
// (_core with -march=native, where the compiler may fuse a multiply-add; _sim without), so the two modules may
// differ in the last bit; each is bit-stable run to run.
#pragma once

#include <algorithm>
#include <cmath>

namespace uvms_wbc {

/// sum_i w_i^2 over the `rows` rows of J (any type with J(i, j)), lower, upper (lo(i), hi(i)) at z (z(j), `n`
/// entries). A level kept as blocks calls it once per block and adds the sums.
template <class Matrix, class Lower, class Upper, class Zeta>
double level_residual_squares(const Matrix& J, const Lower& lo, const Upper& hi, const Zeta& z, long rows,
                              long n) {
  double sum = 0.0;
  for (long i = 0; i < rows; ++i) {
    double v = 0.0;
    for (long j = 0; j < n; ++j) v += J(i, j) * z(j);
    const double w = v - std::min(std::max(v, static_cast<double>(lo(i))), static_cast<double>(hi(i)));
    sum += w * w;
  }
  return sum;
}

/// ||w||: the square root of level_residual_squares.
template <class Matrix, class Lower, class Upper, class Zeta>
double level_residual_norm(const Matrix& J, const Lower& lo, const Upper& hi, const Zeta& z, long rows, long n) {
  return std::sqrt(level_residual_squares(J, lo, hi, z, rows, n));
}

}  // namespace uvms_wbc
