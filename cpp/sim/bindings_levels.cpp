// Python binding of the shipped tasks' level kernels (module uvms_wbc._sim, registered by bindings_sim.cpp):
// uvms_wbc._sim.task_levels, called once per stack step by uvms_wbc.tasks.compiled_levels.
#include <nanobind/nanobind.h>
#include <nanobind/ndarray.h>

#include <cmath>
#include <string>
#include <vector>

#include "../errors.hpp"
#include "task_levels.hpp"

namespace nb = nanobind;
using namespace uvms_wbc;

namespace {

using AnyDoubles = nb::ndarray<const double, nb::device::cpu>;

// `h` as a float64 array of `rows` x `cols` (a vector: rows == 1, any length when cols < 0; a matrix: cols < 0
// accepts any width), its strides in elements. False for anything else: the caller's task takes its Python path.
bool view_of(nb::handle h, long rows, long cols, ArrayView& v, AnyDoubles& keep) {
  if (!nb::try_cast(h, keep, false)) return false;
  if (keep.ndim() == 1 && rows == 1) {
    v = {keep.data(), 1, static_cast<long>(keep.shape(0)), 0, static_cast<long>(keep.stride(0))};
  } else if (keep.ndim() == 2) {
    v = {keep.data(), static_cast<long>(keep.shape(0)), static_cast<long>(keep.shape(1)),
         static_cast<long>(keep.stride(0)), static_cast<long>(keep.stride(1))};
  } else {
    return false;
  }
  return (rows < 0 || v.rows == rows) && (cols < 0 || v.cols == cols);
}

// `h` as a double: a float, or an int converted.
bool as_double(nb::handle h, double& x) {
  return nb::try_cast(h, x, false) || (nb::isinstance<nb::int_>(h) && nb::try_cast(h, x));
}

// One task's level appended to out (false: an input not of the kernel's form, nothing appended).
bool append_level(const nb::tuple& in, long nv, std::vector<double>& out, LevelShape& shape) {
  long kind = -1;
  double gain = 0.0, max_rate = 0.0;
  const size_t size = in.size();
  if (size < 3 || !nb::try_cast(in[0], kind, false) || !as_double(in[1], gain)) return false;
  AnyDoubles k1, k2, k3, k4;
  ArrayView a, b, c, d;
  switch (kind) {
    case KERNEL_ORIENTATION: {      // (kind, gain, max_rate, ref (4,), R (3, 3), J (6, nv))
      if (size != 6 || !as_double(in[2], max_rate) || !view_of(in[3], 1, 4, a, k1) || !view_of(in[4], 3, 3, b, k2) ||
          !view_of(in[5], 6, nv, c, k3))
        return false;
      double e[3];
      quaternion_error(a, b, e);
      append_rows(c, 3, 3, out);
      append_target(e, 3, gain, max_rate, nullptr, out);
      out.insert(out.end(), e, e + 3);
      shape = {3, 3, true};
      return true;
    }
    case KERNEL_TANGENTIAL:         // (kind, gain, max_rate, ref (2,), ff (2,), s (3,), J_sa (3, nv))
    case KERNEL_NORMAL_MOMENT: {    // (kind, gain, max_rate, ref (1,), s (3,), J_sa (3, nv))
      const bool tangential = kind == KERNEL_TANGENTIAL;
      const long m = tangential ? 2 : 1, first = tangential ? 0 : 2, at = tangential ? 5 : 4;  // s's place
      if (size != static_cast<size_t>(at + 2) || !as_double(in[2], max_rate) || !view_of(in[3], 1, m, a, k1) ||
          (tangential && !view_of(in[4], 1, 2, d, k4)) || !view_of(in[at], 1, 3, b, k2) ||
          !view_of(in[at + 1], 3, nv, c, k3))
        return false;
      double e[2];
      for (long i = 0; i < m; ++i) e[i] = a[i] - b[first + i];
      append_rows(c, first, m, out);
      append_target(e, m, gain, max_rate, tangential ? &d : nullptr, out);
      out.insert(out.end(), e, e + m);
      shape = {m, m, true};
      return true;
    }
    case KERNEL_NORMAL_FORCE: {     // (kind, gain, max_rate, ref (1,), f [N], J (1, nv))
      double force = 0.0;
      if (size != 6 || !as_double(in[2], max_rate) || !view_of(in[3], 1, 1, a, k1) || !as_double(in[4], force) ||
          !view_of(in[5], 1, nv, c, k3))
        return false;
      const double e = a[0] - force;
      append_rows(c, 0, 1, out);
      append_target(&e, 1, -gain, max_rate, nullptr, out);
      out.push_back(e);
      shape = {1, 1, true};
      return true;
    }
    case KERNEL_ATTITUDE: {         // (kind, gain, max_rate, ref (2,), eta (nv,))
      if (size != 5 || nv < 6 || !as_double(in[2], max_rate) || !view_of(in[3], 1, 2, a, k1) ||
          !view_of(in[4], 1, nv, b, k2))
        return false;
      const double e[2] = {a[0] - b[3], a[1] - b[4]};
      append_euler_rate_rows(b[3], b[4], nv, out);
      append_target(e, 2, gain, max_rate, nullptr, out);
      out.insert(out.end(), e, e + 2);
      shape = {2, 2, true};
      return true;
    }
    case KERNEL_FIELD_OF_VIEW: {    // (kind, gain, (x_lo, y_lo, x_hi, y_hi) with the buffer, xy (N, 2), J (2N, nv))
      if (size != 5 || !view_of(in[2], 1, 4, a, k1) || !view_of(in[3], -1, 2, b, k2) ||
          !view_of(in[4], 2 * b.rows, nv, c, k3) || b.rows < 1)
        return false;
      const long m = 2 * b.rows;
      append_rows(c, 0, m, out);
      for (int side = 0; side < 2; ++side)
        for (long i = 0; i < m; ++i) out.push_back(gain * (a[2 * side + i % 2] - b(i / 2, i % 2)));
      shape = {m, 0, false};
      return true;
    }
    case KERNEL_FRAME_POSITION: {   // (kind, gain, max_rate, ref (3,), p (3,), J (6, nv))
      if (size != 6 || !as_double(in[2], max_rate) || !view_of(in[3], 1, 3, a, k1) || !view_of(in[4], 1, 3, b, k2) ||
          !view_of(in[5], 6, nv, c, k3))
        return false;
      const double e[3] = {a[0] - b[0], a[1] - b[1], a[2] - b[2]};
      append_rows(c, 0, 3, out);
      append_target(e, 3, gain, max_rate, nullptr, out);
      out.insert(out.end(), e, e + 3);
      shape = {3, 3, true};
      return true;
    }
    case KERNEL_POSTURE: {          // (kind, gain, max_rate, ref (n,), joint angles (n,))
      if (size != 5 || !as_double(in[2], max_rate) || !view_of(in[4], 1, -1, b, k2) || b.cols > nv ||
          !view_of(in[3], 1, b.cols, a, k1))
        return false;
      const long n = b.cols;
      std::vector<double> e(static_cast<size_t>(n));
      std::vector<long> joints(static_cast<size_t>(n));
      for (long i = 0; i < n; ++i) {
        e[i] = a[i] - b[i];
        joints[i] = i;
      }
      append_joint_rows(joints.data(), n, n, nv, out);
      append_target(e.data(), n, gain, max_rate, nullptr, out);
      out.insert(out.end(), e.begin(), e.end());
      shape = {n, n, true};
      return true;
    }
    case KERNEL_JOINT_LIMITS: {     // (kind, gain, buffer, (q_lo, q_hi, v_lo, v_hi) (4, k), joints (k,) int64, q (n,))
      double buffer = 0.0;
      nb::ndarray<const int64_t, nb::ndim<1>, nb::device::cpu> index;
      if (size != 6 || !as_double(in[2], buffer) || !view_of(in[3], 4, -1, a, k1) ||
          !nb::try_cast(in[4], index, false) || static_cast<long>(index.shape(0)) != a.cols ||
          !view_of(in[5], 1, -1, b, k2) || b.cols > nv)
        return false;
      const long count = a.cols, n = b.cols;
      std::vector<long> joints(static_cast<size_t>(count));
      for (long i = 0; i < count; ++i) {
        joints[i] = static_cast<long>(index.data()[i * index.stride(0)]);
        if (joints[i] < 0 || joints[i] >= n) return false;
      }
      append_joint_rows(joints.data(), count, n, nv, out);
      std::vector<double> lower(static_cast<size_t>(count)), upper(static_cast<size_t>(count));
      for (long i = 0; i < count; ++i) {
        const double q = b[joints[i]];
        lower[i] = nan_max(gain * ((a(0, i) + buffer) - q), a(2, i));
        upper[i] = nan_min(gain * ((a(1, i) - buffer) - q), a(3, i));
      }
      for (long i = 0; i < count; ++i) out.push_back(nan_min(lower[i], upper[i]));
      for (long i = 0; i < count; ++i) out.push_back(nan_max(lower[i], upper[i]));
      shape = {count, 0, false};
      return true;
    }
    default:
      return false;
  }
}

}  // namespace

void bind_levels(nb::module_& m) {
  m.def(
      "task_levels",
      [](nb::sequence tasks, long nv) {
        if (nv < 1) throw ParameterError("task_levels: nv must be >= 1, got " + std::to_string(nv));
        std::vector<double> out;
        out.reserve(512);
        nb::list shapes;
        for (nb::handle item : tasks) {
          LevelShape shape;
          const size_t start = out.size();
          nb::tuple in;
          bool ok = nb::try_cast(item, in, false) && append_level(in, nv, out, shape);
          for (size_t i = start; ok && i < out.size(); ++i) ok = std::isfinite(out[i]);
          if (!ok) {           // not the kernel's form, or a non-finite row: the task's Python path says why
            out.resize(start);
            shapes.append(nb::none());
            continue;
          }
          shapes.append(nb::make_tuple(shape.m, shape.ne, shape.equality));
        }
        nb::bytes data(reinterpret_cast<const char*>(out.data()), out.size() * sizeof(double));
        return nb::make_tuple(data, shapes);
      },
      nb::arg("tasks"), nb::arg("nv"),
      "Every task's level in one pass: (data, shapes). data: the float64 values, task after task, each J (m, nv) "
      "row-major, lower (m), upper (m; absent for an equality, whose upper is lower) and the error (ne); shapes: "
      "per task (m, ne, equality), or None for an input not of its kernel's form or a level that is not finite "
      "(that task's Python path builds it, or says what is wrong).");
  m.attr("TASK_KERNELS") = nb::make_tuple("orientation", "tangential_moments", "normal_moment", "normal_force",
                                          "vehicle_attitude", "field_of_view", "frame_position", "posture",
                                          "joint_limits");
}
