// The shipped tasks' levels from an observation's arrays (uvms_wbc.tasks.compiled_levels): one call builds the
// rows lower <= J zeta <= upper and the error e of every task of a stack step, with the floating-point operations
// of the Python tasks' reference law (the same bits: tests/test_compiled_levels.py).
#pragma once

#include <vector>

namespace uvms_wbc {

// The kinds of level the kernel builds (uvms_wbc.tasks.compiled_levels names them).
enum TaskKernel : int {
  KERNEL_ORIENTATION = 0,     // omega = J[3:6] zeta = lambda qerr(q*, q): 3 rows
  KERNEL_TANGENTIAL = 1,      // J_sa[0:2] zeta = lambda (s* - s[0:2]) + ds*/dt: 2 rows
  KERNEL_NORMAL_MOMENT = 2,   // J_sa[2] zeta = lambda (a_n* - a_n): 1 row
  KERNEL_NORMAL_FORCE = 3,    // J zeta = -lambda (f* - f): 1 row
  KERNEL_ATTITUDE = 4,        // [roll_dot, pitch_dot] = lambda ([roll*, pitch*] - [roll, pitch]): 2 rows
  KERNEL_FIELD_OF_VIEW = 5,   // lambda (lo - xy) <= J_image zeta <= lambda (hi - xy): 2 rows per point
  KERNEL_FRAME_POSITION = 6,  // p_dot = J[:3] zeta = lambda (p* - p): 3 rows
  KERNEL_POSTURE = 7,         // q_dot = lambda (q* - q) on every joint: n rows
  KERNEL_JOINT_LIMITS = 8,    // a velocity damper on the chosen joints' positions and rates: one row each
};
constexpr int KERNEL_COUNT = 9;

// A read-only float64 matrix with numpy's element strides (a vector is one row).
struct ArrayView {
  const double* data = nullptr;
  long rows = 0, cols = 0, row_stride = 0, col_stride = 0;
  double operator()(long i, long j) const { return data[i * row_stride + j * col_stride]; }
  double operator[](long j) const { return data[j * col_stride]; }   // a vector's entry (rows == 1)
};

// What a kernel appended to the output: m rows of J (row-major, m x nv), lower (m), upper (m, absent when
// equality: the same as lower), the error (ne).
struct LevelShape {
  long m = 0, ne = 0;
  bool equality = true;
};

// The equality target lambda * e (the force law passes -lambda), its norm capped at max_rate (NaN: no cap) with
// its direction kept, plus ff (nullptr: none), appended to out.
void append_target(const double* e, long size, double gain, double max_rate, const ArrayView* ff,
                   std::vector<double>& out);

// J's rows [first, first + m) (nv columns) appended row-major.
void append_rows(const ArrayView& J, long first, long m, std::vector<double>& out);

// The quaternion error of paper Sec. 3.1.1: twice the vector part of ref (x) q(R)^-1, sign chosen so that the
// scalar part is >= 0. ref: (w, x, y, z), unit; R: the frame's rotation in I.
void quaternion_error(const ArrayView& ref, const ArrayView& R, double out[3]);

// (2, nv) rows of ZYX Euler rates [roll_dot, pitch_dot] = T(roll, pitch) omega_B on the base's angular velocity
// zeta[3:6], zeros elsewhere, appended row-major.
void append_euler_rate_rows(double roll, double pitch, long nv, std::vector<double>& out);

// The joint-rate rows of the joint angles `joints` (indices into the n joint angles): row i has a one at column
// nv - n + joints[i], zeros elsewhere; appended row-major.
void append_joint_rows(const long* joints, long count, long n, long nv, std::vector<double>& out);

// numpy's maximum and minimum: NaN if either is NaN.
double nan_max(double a, double b);
double nan_min(double a, double b);

}  // namespace uvms_wbc
