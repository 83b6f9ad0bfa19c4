// Python bindings of the compiled camera observation and the record's level residuals (module uvms_wbc._sim,
// registered by bindings_sim.cpp), with their argument checks.
#include <nanobind/eigen/dense.h>
#include <nanobind/nanobind.h>
#include <nanobind/ndarray.h>
#include <nanobind/stl/string.h>
#include <nanobind/stl/tuple.h>

#include <string>
#include <vector>

#include "../errors.hpp"
#include "../level_residual.hpp"
#include "camera.hpp"

namespace nb = nanobind;
using namespace uvms_wbc;

namespace {

using Doubles = nb::ndarray<const double, nb::ndim<1>, nb::c_contig, nb::device::cpu>;
using Strided = nb::ndarray<const double, nb::device::cpu>;     // any layout

std::string shape_text(const Strided& a) {
  std::string out = "(";
  for (size_t i = 0; i < a.ndim(); ++i) out += (i ? ", " : "") + std::to_string(a.shape(i));
  return out + (a.ndim() == 1 ? ",)" : ")");
}

// `h` as a float64 array: as it is when it is one, else numpy.asarray(h, float64) (held in `kept`); anything
// that is not an array of real numbers is a ShapeError naming `what`.
Strided strided(nb::handle h, nb::object& kept, const char* what) {
  Strided a;
  if (nb::try_cast(h, a, false)) return a;
  static nb::object asarray = nb::module_::import_("numpy").attr("asarray");
  try {
    kept = asarray(h, "float64");
  } catch (nb::python_error&) {
    kept = nb::none();
  }
  if (!kept.is_valid() || kept.is_none() || !nb::try_cast(kept, a, false))
    throw ShapeError(std::string("CameraObserver.observe: ") + what + " must be an array of real numbers, got " +
                     nb::cast<std::string>(nb::str(nb::handle(h.type()).attr("__name__"))));
  return a;
}

// `a` (rows x cols; a vector: (rows,) or (rows, 1); cols Eigen::Dynamic: any width) copied into an Eigen
// matrix, read through its strides; a ShapeError naming `what` for any other shape.
template <int Rows, int Cols>
Eigen::Matrix<double, Rows, Cols> copied(const Strided& a, const char* what) {
  const bool vector = Cols == 1 && a.ndim() == 1;
  const size_t cols = vector ? 1 : (a.ndim() == 2 ? a.shape(1) : 0);
  if (!(vector || a.ndim() == 2) || a.shape(0) != static_cast<size_t>(Rows) || cols == 0 ||
      (Cols != Eigen::Dynamic && cols != static_cast<size_t>(Cols)))
    throw ShapeError(std::string("CameraObserver.observe: ") + what + " must be (" + std::to_string(Rows) +
                     (Cols == 1 ? ",)" : Cols == Eigen::Dynamic ? ", nv)" : ", " + std::to_string(Cols) + ")") +
                     ", got " + shape_text(a));
  Eigen::Matrix<double, Rows, Cols> out(Rows, static_cast<Eigen::Index>(cols));
  const int64_t rs = a.stride(0), cs = vector ? 0 : a.stride(1);
  for (Eigen::Index i = 0; i < Rows; ++i)
    for (Eigen::Index j = 0; j < out.cols(); ++j) out(i, j) = a.data()[i * rs + j * cs];
  return out;
}
nb::list indices(const std::vector<long>& v) {
  nb::list out;
  for (long i : v) out.append(i);
  return out;
}

// (status, message, behind, outside) of a refused camera view: the message in uvms_wbc.vision's words, its
// numbers formatted by Python (z_min as repr does) so that it reads as the numpy code's did.
nb::tuple refusal(const CameraView& v, double z_min) {
  const nb::str text(camera_status_text(v.status));
  nb::list behind = indices(v.status == CAMERA_RAY_BEHIND_A ? v.rays : v.behind), outside = indices(v.outside);
  nb::object message;
  switch (v.status) {
    case CAMERA_FAR_SIDE:
      message = nb::str("{} (distance {:.4g} m along the normal)").format(text, v.depth);
      break;
    case CAMERA_NOT_IN_IMAGE: {
      nb::list parts;
      if (!v.behind.empty())
        parts.append(nb::str("points {} are behind the camera (z_C <= z_min = {!r} m)").format(behind, z_min));
      if (!v.outside.empty()) parts.append(nb::str("points {} are outside the field of view").format(outside));
      message = nb::str("target not visible: {}").format(nb::str("; ").attr("join")(parts));
      break;
    }
    case CAMERA_RAY_BEHIND_A:
      message = nb::str("points {} do not reproject in front of the virtual camera (the camera is on the far "
                        "side of the target plane)").format(behind);
      break;
    default:
      message = nb::str("{} (a = {:.3g}): no moments").format(text, v.area);
  }
  return nb::make_tuple(v.status, message, behind, outside);
}

}  // namespace

void bind_camera(nb::module_& m) {
  nb::class_<CameraObserver>(m, "CameraObserver",
                             "The paper's camera observation (uvms_wbc.scene.Scene.extend) for one camera and target.")
      .def(
          "__init__",
          [](CameraObserver* self, const Eigen::Matrix3d& R_E_C, const Eigen::Vector3d& l_c_E,
             const Eigen::Matrix<double, 6, 6>& twist, const RowMatrix& points, const Eigen::Vector3d& normal,
             const Eigen::Vector3d& centroid, const Eigen::Matrix3d& R_I_A, const Eigen::Vector4d& bounds,
             double z_min, double min_rz, double min_area) {
            if (points.rows() < 1 || points.cols() != 3)
              throw ShapeError("CameraObserver: points_I must be (N, 3) with N >= 1, got (" +
                               std::to_string(points.rows()) + ", " + std::to_string(points.cols()) + ")");
            check_finite_array(R_E_C, "CameraObserver: R_E_C");
            check_finite_array(l_c_E, "CameraObserver: l_c_E");
            check_finite_array(twist, "CameraObserver: twist");
            check_finite_array(points, "CameraObserver: points_I");
            check_finite_array(normal, "CameraObserver: normal_I");
            check_finite_array(centroid, "CameraObserver: centroid_I");
            check_finite_array(R_I_A, "CameraObserver: R_I_A");
            check_finite_array(bounds, "CameraObserver: bounds");
            check_positive(z_min, "CameraObserver: z_min");
            check_non_negative(min_rz, "CameraObserver: min_rz");
            check_non_negative(min_area, "CameraObserver: min_area");
            new (self) CameraObserver(R_E_C, l_c_E, twist, points, normal, centroid, R_I_A, bounds, z_min, min_rz,
                                      min_area);
          },
          nb::arg("R_E_C"), nb::arg("l_c_E"), nb::arg("twist"), nb::arg("points_I"), nb::arg("normal_I"),
           nb::arg("centroid_I"), nb::arg("R_I_A"), nb::arg("bounds"), nb::arg("z_min"), nb::arg("min_rz"),
           nb::arg("min_area"))
      .def(
          "observe",
          [](const CameraObserver& c, nb::handle R_in, nb::handle p_in, nb::handle J_in, double a_star,
             double z_star, bool has_offset, nb::handle offset_in) {
            // copied from the arrays as they are laid out (nanobind's Eigen conversion of a row-major or
            // read-only array cost three times the camera's own arithmetic)
            nb::object kept[4];
            const Eigen::Matrix3d R_I_E = copied<3, 3>(strided(R_in, kept[0], "R_I_E"), "R_I_E");
            const Eigen::Vector3d p_I_E = copied<3, 1>(strided(p_in, kept[1], "p_I_E"), "p_I_E");
            const Eigen::Vector2d offset = copied<2, 1>(strided(offset_in, kept[2], "offset"), "offset");
            const Strided J_arg = strided(J_in, kept[3], "J_m_E");
            if (J_arg.ndim() != 2 || J_arg.shape(0) != 6 || J_arg.shape(1) < 1)
              throw ShapeError("CameraObserver.observe: J_m_E must be (6, nv), got " + shape_text(J_arg));
            const Eigen::MatrixXd J_m_E = copied<6, Eigen::Dynamic>(J_arg, "J_m_E");
            check_finite_array(R_I_E, "CameraObserver.observe: R_I_E");
            check_finite_array(p_I_E, "CameraObserver.observe: p_I_E");
            check_finite_array(J_m_E, "CameraObserver.observe: J_m_E");
            check_finite_array(offset, "CameraObserver.observe: offset");
            check_positive(a_star, "CameraObserver.observe: a_star");
            check_positive(z_star, "CameraObserver.observe: z_star");
            CameraView v = c.observe(R_I_E, p_I_E, J_m_E, a_star, z_star, has_offset, offset);
            if (v.status != CAMERA_SEEN) return refusal(v, c.z_min());
            // one buffer (numpy's per-array export costs more than the camera's arithmetic)
            std::vector<double> out;
            out.reserve(static_cast<size_t>(15 + v.xy.size() + v.J_sa.size() + v.J_image.size()));
            for (int i = 0; i < 3; ++i)
              for (int j = 0; j < 3; ++j) out.push_back(v.R_I_C(i, j));
            out.insert(out.end(), v.p_I_C.data(), v.p_I_C.data() + 3);
            out.insert(out.end(), v.s.data(), v.s.data() + 3);
            for (const RowMatrix* block : {&v.xy, &v.J_sa, &v.J_image})   // row-major: their data in order
              out.insert(out.end(), block->data(), block->data() + block->size());
            return nb::make_tuple(v.status, nb::bytes(reinterpret_cast<const char*>(out.data()),
                                                      out.size() * sizeof(double)),
                                  static_cast<long>(v.xy.rows()));
          },
          nb::arg("R_I_E").none(), nb::arg("p_I_E").none(), nb::arg("J_m_E").none(), nb::arg("a_star"),
          nb::arg("z_star"), nb::arg("has_offset"), nb::arg("offset").none(),
          "(0, data, N) when the target is seen, data the float64 bytes of R_I_C (3, 3), p_I_C (3,), s (3,), "
          "xy (N, 2), J_sa (3, nv) and J_image (2N, nv), each row-major; else (status, message, behind, "
          "outside): the status (camera_status_text), the message naming the points and values, the indices of "
          "the points behind the camera (or whose ray misses A) and of those outside the image.");
  m.def("camera_status_text", &camera_status_text, nb::arg("status"),
        "What a status of CameraObserver.observe means (the one table; '' for an unknown code).");
  m.attr("CAMERA_POINTS_COINCIDE") = static_cast<int>(CAMERA_POINTS_COINCIDE);

  m.def(
      "level_residuals",
      [](nb::iterable levels, Doubles zeta) {
        // each level's ||J zeta - clip(J zeta, lower, upper)|| (uvms_wbc.solvers.Level: J (m, n), lower, upper (m,)),
        // by the one kernel (cpp/level_residual.hpp)
        using Matrix = nb::ndarray<const double, nb::ndim<2>, nb::device::cpu>;
        using Vector = nb::ndarray<const double, nb::ndim<1>, nb::device::cpu>;
        const size_t n = zeta.shape(0);
        check_finite_array(Eigen::Map<const Eigen::VectorXd>(zeta.data(), static_cast<Eigen::Index>(n)),
                           "level_residuals: zeta");
        std::vector<double> out;
        for (nb::handle level : levels) {   // any iterable (a generator too), read once
          const std::string which = "level_residuals: level " + std::to_string(out.size());
          Matrix J;
          Vector lower, upper;
          // getattr with a default: an entry without the attributes is named below, never a Python error thrown here
          if (!nb::try_cast(nb::getattr(level, "J", nb::none()), J) ||
              !nb::try_cast(nb::getattr(level, "lower", nb::none()), lower) ||
              !nb::try_cast(nb::getattr(level, "upper", nb::none()), upper))
            throw ShapeError(which + ": J must be a float64 (m, n) array and lower, upper float64 (m,) arrays");
          const size_t m = J.shape(0);
          if (J.shape(1) != n || lower.shape(0) != m || upper.shape(0) != m)
            throw ShapeError(which + ": J is not (m, len(zeta)) or its bounds not (m,)");
          out.push_back(level_residual_norm(J, lower, upper, zeta, static_cast<long>(m), static_cast<long>(n)));
        }
        return Eigen::VectorXd(Eigen::Map<const Eigen::VectorXd>(out.data(), static_cast<Eigen::Index>(out.size())));
      },
      nb::arg("levels"), nb::arg("zeta"),
      "Each level's residual ||w||, w = J zeta - clip(J zeta, lower, upper), as the record keeps it.");
}
