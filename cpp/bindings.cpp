// Python bindings of the compiled core (module uvms_wbc._core).
#include <nanobind/eigen/dense.h>
#include <nanobind/nanobind.h>
#include <nanobind/ndarray.h>

#include "level_qp.hpp"

namespace nb = nanobind;
using uvms_wbc::LevelQP;

namespace {

using Array2 = nb::ndarray<nb::numpy, double, nb::ndim<2>>;
using Array1 = nb::ndarray<nb::numpy, double, nb::ndim<1>>;

// A writable numpy view on a row-major buffer that LevelQP owns (it keeps the LevelQP alive).
Array2 view(uvms_wbc::RowMatrix& m) {
  size_t shape[2] = {static_cast<size_t>(m.rows()), static_cast<size_t>(m.cols())};
  return Array2(m.data(), 2, shape, nb::handle());
}

Array1 view(Eigen::VectorXd& v) {
  size_t shape[1] = {static_cast<size_t>(v.size())};
  return Array1(v.data(), 1, shape, nb::handle());
}

}  // namespace

NB_MODULE(_core, m) {
  m.doc() = "uvms_wbc's compiled core: ProxSuite dense QPs kept and warm-started across calls.";
  m.attr("STATUS_SOLVED") = uvms_wbc::status_solved();
  m.attr("STATUS_MAX_ITER") = uvms_wbc::status_max_iter();
  m.def("status_name", &uvms_wbc::status_name, nb::arg("status"), "Name of a ProxSuite status integer.");

  nb::class_<LevelQP>(m, "LevelQP",
                      "One ProxSuite dense QP of fixed sizes over x = (y, w): d free coordinates, s slacks, nc "
                      "inequality rows (the last s carry -I on w). H, g, C, l, u are views on buffers it owns.")
      .def(nb::init<int, int, int, double, int, bool>(), nb::arg("d"), nb::arg("s"), nb::arg("nc"),
           nb::arg("eps_abs"), nb::arg("max_iter"), nb::arg("bcl_update") = true)
      .def_ro("d", &LevelQP::d)
      .def_ro("s", &LevelQP::s)
      .def_ro("nc", &LevelQP::nc)
      .def_rw("fresh", &LevelQP::fresh)
      .def_prop_ro("H", [](LevelQP& q) { return view(q.H); }, nb::rv_policy::reference_internal)
      .def_prop_ro("g", [](LevelQP& q) { return view(q.g); }, nb::rv_policy::reference_internal)
      .def_prop_ro("C", [](LevelQP& q) { return view(q.C); }, nb::rv_policy::reference_internal)
      .def_prop_ro("l", [](LevelQP& q) { return view(q.l); }, nb::rv_policy::reference_internal)
      .def_prop_ro("u", [](LevelQP& q) { return view(q.u); }, nb::rv_policy::reference_internal)
      .def(
          "run",
          [](LevelQP& q) {
            {
              nb::gil_scoped_release release;
              q.run();
            }
            const uvms_wbc::QPInfo in = q.info();
            return nb::make_tuple(Eigen::VectorXd(q.x()), in.status, in.iterations);
          },
          "init (first call) or update, then solve; returns (a copy of x, status, iterations).")
      .def_prop_ro("z", [](const LevelQP& q) { return Eigen::VectorXd(q.z()); }, "Inequality multipliers (copy).")
      .def_prop_ro("iterations", [](const LevelQP& q) { return q.info().iterations; })
      .def_prop_ro("primal_residual", [](const LevelQP& q) { return q.info().primal_residual; })
      .def_prop_ro("dual_residual", [](const LevelQP& q) { return q.info().dual_residual; })
      .def_prop_ro("duality_gap", [](const LevelQP& q) { return q.info().duality_gap; })
      .def_prop_ro("objective", [](const LevelQP& q) { return q.info().objective; })
      .def("complementary", &LevelQP::complementary,
           "Does every clearly nonzero multiplier of the last solve sit on an active bound?");
}
