// Python binding of the stack step's kinematics in one call (module uvms_wbc._sim, registered by
// bindings_sim.cpp): uvms_wbc._sim.kinematic_view, read by uvms_wbc.observation.KinematicObserver.
#include <nanobind/eigen/dense.h>
#include <nanobind/nanobind.h>
#include <nanobind/ndarray.h>
#include <nanobind/stl/vector.h>

#include <string>
#include <vector>

#include "../errors.hpp"
#include "dynamics.hpp"

namespace nb = nanobind;
using namespace uvms_wbc;

void bind_frames(nb::module_& m) {
  m.def(
      "kinematic_view",
      [](Dynamics& d, const Eigen::VectorXd& q, const std::vector<int>& frames, int local) {
        check_size(q, d.nq(), "kinematic_view: q");
        check_finite_array(q, "kinematic_view: q");
        for (int id : frames)
          if (id < 0 || id >= d.nframes())
            throw ParameterError("kinematic_view: frame id " + std::to_string(id) + " is not in the model (0 to " +
                                 std::to_string(d.nframes() - 1) + ")");
        const int nv = d.nv();
        std::vector<double> out;
        out.reserve(static_cast<size_t>(nv) * (1 + 12 * frames.size()) + 16 * frames.size());
        const Eigen::VectorXd eta = d.pose(q);
        out.insert(out.end(), eta.data(), eta.data() + nv);
        d.kinematics(q);
        for (int id : frames) d.append_frame(id, id == local, out);
        return nb::bytes(reinterpret_cast<const char*>(out.data()), out.size() * sizeof(double));
      },
      nb::arg("dynamics"), nb::arg("q"), nb::arg("frames"), nb::arg("local"),
      "The joint kinematics at q (pinocchio.computeJointJacobians) and, as float64 bytes: eta (nv,) "
      "(Dynamics.pose), then per frame of `frames` its rotation in I (3, 3), origin (3,) and quaternion (w, x, y, z), its "
      "LOCAL_WORLD_ALIGNED Jacobian (6, nv) and, for the frame `local` (-1: none), its LOCAL Jacobian (6, nv); "
      "every matrix row-major.");
  m.def(
      "pose_rows",
      [](const Dynamics& d, nb::ndarray<const double, nb::ndim<2>, nb::c_contig, nb::device::cpu> qs) {
        if (qs.shape(1) != static_cast<size_t>(d.nq()))
          throw ShapeError("pose_rows: q rows must have " + std::to_string(d.nq()) + " entries, got " +
                           std::to_string(qs.shape(1)));
        const Eigen::Index rows = static_cast<Eigen::Index>(qs.shape(0));
        using Rows = Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>;
        const Eigen::Map<const Rows> Q(qs.data(), rows, d.nq());
        check_finite_array(Q, "pose_rows: q");
        Rows out(rows, d.nv());
        for (Eigen::Index i = 0; i < rows; ++i) out.row(i) = d.pose(Q.row(i).transpose()).transpose();
        return out;
      },
      nb::arg("dynamics"), nb::arg("q"),
      "eta (Dynamics.pose) of every row of q (rows, nq): (rows, nv).");
}
