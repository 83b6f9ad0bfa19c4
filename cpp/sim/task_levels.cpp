// The shipped tasks' level kernels (task_levels.hpp). Each operation is the one the Python task performs, in its
// order: an entry of lambda * e is one product, a norm the sum of squares from the first entry on (numpy's dot
// of a short vector), the cap one quotient and one product per entry.
#include "task_levels.hpp"

#include <Eigen/Geometry>

#include <cmath>

namespace uvms_wbc {

void append_target(const double* e, long size, double gain, double max_rate, const ArrayView* ff,
                   std::vector<double>& out) {
  const size_t start = out.size();
  for (long i = 0; i < size; ++i) out.push_back(gain * e[i]);
  if (!std::isnan(max_rate)) {
    double squares = 0.0;
    for (long i = 0; i < size; ++i) {
      const double x = out[start + i];
      squares = i == 0 ? x * x : squares + x * x;
    }
    const double length = std::sqrt(squares);
    if (!(length <= max_rate)) {         // (a NaN length scales too, as rate * (max_rate / length) does)
      const double scale = max_rate / length;
      for (long i = 0; i < size; ++i) out[start + i] = out[start + i] * scale;
    }
  }
  if (ff != nullptr)
    for (long i = 0; i < size; ++i) out[start + i] = out[start + i] + (*ff)[i];
}

void append_rows(const ArrayView& J, long first, long m, std::vector<double>& out) {
  for (long i = first; i < first + m; ++i)
    for (long j = 0; j < J.cols; ++j) out.push_back(J(i, j));
}

void quaternion_error(const ArrayView& ref, const ArrayView& R, double out[3]) {
  const Eigen::Quaterniond target(ref[0], ref[1], ref[2], ref[3]);
  Eigen::Matrix3d rotation;
  for (int i = 0; i < 3; ++i)
    for (int j = 0; j < 3; ++j) rotation(i, j) = R(i, j);
  const Eigen::Quaterniond current(rotation);
  const Eigen::Quaterniond err = target * current.conjugate();
  const double sign = err.w() >= 0.0 ? 2.0 : -2.0;
  out[0] = sign * err.x();
  out[1] = sign * err.y();
  out[2] = sign * err.z();
}

void append_euler_rate_rows(double roll, double pitch, long nv, std::vector<double>& out) {
  const double sr = std::sin(roll), cr = std::cos(roll), tp = std::tan(pitch);
  const double rows[2][3] = {{1.0, sr * tp, cr * tp}, {0.0, cr, -sr}};
  for (const auto& row : rows)
    for (long j = 0; j < nv; ++j) out.push_back(j >= 3 && j < 6 ? row[j - 3] : 0.0);
}

void append_joint_rows(const long* joints, long count, long n, long nv, std::vector<double>& out) {
  for (long i = 0; i < count; ++i)
    for (long j = 0; j < nv; ++j) out.push_back(j == nv - n + joints[i] ? 1.0 : 0.0);
}

double nan_max(double a, double b) { return std::isnan(a) || std::isnan(b) ? std::nan("") : (a < b ? b : a); }
double nan_min(double a, double b) { return std::isnan(a) || std::isnan(b) ? std::nan("") : (b < a ? b : a); }

}  // namespace uvms_wbc
