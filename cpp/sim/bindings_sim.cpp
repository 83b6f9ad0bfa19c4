// Python bindings of the compiled plant and inner loop (module uvms_wbc._sim).
#include <nanobind/eigen/dense.h>
#include <nanobind/nanobind.h>
#include <nanobind/ndarray.h>
#include <nanobind/stl/string.h>
#include <nanobind/stl/tuple.h>

#include <algorithm>
#include <cmath>
#include <tuple>

#include "../level_residual.hpp"
#include "allocation.hpp"
#include "camera.hpp"
#include "dynamics.hpp"
#include "inner_loop.hpp"
#include "plant.hpp"
#include "velocity_controller.hpp"

namespace nb = nanobind;
using namespace uvms_wbc;

namespace {

using Stack3 = nb::ndarray<const double, nb::ndim<3>, nb::c_contig, nb::device::cpu>;
using Stack2 = nb::ndarray<const double, nb::ndim<2>, nb::c_contig, nb::device::cpu>;
using Ints = nb::ndarray<const int64_t, nb::ndim<1>, nb::c_contig, nb::device::cpu>;
using Doubles = nb::ndarray<const double, nb::ndim<1>, nb::c_contig, nb::device::cpu>;
using Mask = Eigen::Matrix<bool, Eigen::Dynamic, 1>;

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

std::vector<HydroElement> elements(Ints joint, Stack3 action, Stack3 added, Stack2 lin, Stack2 quad) {
  const size_t ne = joint.shape(0);
  auto fits = [ne](size_t n0, size_t n1, size_t n2) { return n0 == ne && n1 == 6 && n2 == 6; };
  if (!fits(action.shape(0), action.shape(1), action.shape(2)) || !fits(added.shape(0), added.shape(1), added.shape(2)) ||
      lin.shape(0) != ne || lin.shape(1) != 6 || quad.shape(0) != ne || quad.shape(1) != 6)
    throw std::invalid_argument("hydrodynamic elements: joint (ne,), action and added mass (ne, 6, 6), damping (ne, 6)");
  std::vector<HydroElement> out(ne);
  for (size_t e = 0; e < ne; ++e) {
    out[e].joint = static_cast<int>(joint(e));
    for (int i = 0; i < 6; ++i) {
      for (int j = 0; j < 6; ++j) {
        out[e].action(i, j) = action(e, i, j);
        out[e].added_mass(i, j) = added(e, i, j);
      }
      out[e].linear_damping[i] = lin(e, i);
      out[e].quadratic_damping[i] = quad(e, i);
    }
  }
  return out;
}

Mask mask(const BoolArray& a) { return a.matrix(); }

}  // namespace

NB_MODULE(_sim, m) {
  m.doc() = "uvms_wbc's compiled plant: UVMS dynamics on Pinocchio, plant step, velocity controller, thrust "
            "allocation and the 1 kHz inner loop.";

  nb::class_<Dynamics>(m, "Dynamics", "M(q) and n(q, v) of a UVMS (rigid body + hydrodynamics + joint friction).")
      .def(
          "__init__",
          [](Dynamics* self, const std::string& model, const std::string& water, Ints joint, Stack3 action,
             Stack3 added, Stack2 lin, Stack2 quad, const Eigen::VectorXd& friction, bool damping, bool friction_on) {
            new (self) Dynamics(model, water, elements(joint, action, added, lin, quad), friction, damping, friction_on);
          },
          nb::arg("model"), nb::arg("water"), nb::arg("joint"), nb::arg("action"), nb::arg("added_mass"),
          nb::arg("linear_damping"), nb::arg("quadratic_damping"), nb::arg("friction"), nb::arg("damping"),
          nb::arg("friction_on"))
      .def_prop_ro("nq", &Dynamics::nq)
      .def_prop_ro("nv", &Dynamics::nv)
      .def(
          "compute",
          [](Dynamics& d, const Eigen::VectorXd& q, const Eigen::VectorXd& v) {
            if (q.size() != d.nq() || v.size() != d.nv()) throw std::invalid_argument("q (nq,) and v (nv,)");
            Eigen::MatrixXd M;
            Eigen::VectorXd n;
            d.compute(q, v, M, n);
            return nb::make_tuple(M, n);
          },
          nb::arg("q"), nb::arg("v"), "(M, n) at (q, v).")
      .def(
          "frame",
          [](Dynamics& d, const Eigen::VectorXd& q, int id) {
            if (q.size() != d.nq()) throw std::invalid_argument("q (nq,)");
            if (id < 0 || id >= d.nframes()) throw std::invalid_argument("frame id out of range");
            d.kinematics(q);
            FrameState s;
            d.frame(id, s);
            return nb::make_tuple(Eigen::Vector3d(s.position), Eigen::MatrixXd(s.jacobian));
          },
          nb::arg("q"), nb::arg("frame"), "(origin in I, LOCAL_WORLD_ALIGNED Jacobian (6, nv)) of a frame at q.")
      .def(
          "pose",
          [](const Dynamics& d, const Eigen::VectorXd& q) {
            if (q.size() != d.nq()) throw std::invalid_argument("q (nq,)");
            return d.pose(q);
          },
          nb::arg("q"), "eta = [position, roll, pitch, yaw, joint angles] (nv,) of q.");

  nb::class_<Allocator>(m, "Allocator", "Thrust allocation within limits (pseudo-inverse, else BVLS).")
      .def(nb::init<Eigen::MatrixXd, Eigen::MatrixXd, Eigen::VectorXd, Eigen::VectorXd, double, double, double, int>(),
           nb::arg("matrix"), nb::arg("inverse"), nb::arg("min_thrust"), nb::arg("max_thrust"), nb::arg("eps"),
           nb::arg("sat_tol"), nb::arg("tol"), nb::arg("max_iter"))
      .def(
          "allocate",
          [](const Allocator& a, const Eigen::Matrix<double, 6, 1>& tau) {
            Eigen::VectorXd thrust;
            BoolArray sat;
            const bool ok = a.allocate(tau, thrust, sat);
            return nb::make_tuple(thrust, mask(sat), ok);
          },
          nb::arg("wrench"), "(thrust (k,), saturated (k,), converged).");

  m.def(
      "bounded_least_squares",
      [](const Eigen::MatrixXd& A, const Eigen::VectorXd& b, const Eigen::VectorXd& lo, const Eigen::VectorXd& hi,
         double tol, int max_iter) {
        if (b.size() != A.rows() || lo.size() != A.cols() || hi.size() != A.cols())
          throw std::invalid_argument("A (m, n), b (m,), bounds (n,)");
        if (!(lo.array() < hi.array()).all()) throw std::invalid_argument("bounds must have lower < upper");
        Eigen::VectorXd x;
        const BvlsResult r = bounded_least_squares(A, b, lo, hi, tol, max_iter, x);
        return nb::make_tuple(x, r.status, r.iterations, r.optimality);
      },
      nb::arg("A"), nb::arg("b"), nb::arg("lower"), nb::arg("upper"), nb::arg("tol"), nb::arg("max_iter"),
      "min ||A x - b||^2 within bounds: (x, status, iterations, optimality), statuses as scipy's bvls.");

  nb::class_<VelocityController>(m, "VelocityController", "The velocity controller with allocation.")
      .def(nb::init<Dynamics&, const Allocator&, Eigen::VectorXd, Eigen::VectorXd, double, Eigen::VectorXd,
                    Eigen::MatrixXd, Eigen::VectorXd, Eigen::VectorXd, int>(),
           nb::arg("model"), nb::arg("allocator"), nb::arg("kp"), nb::arg("ki"), nb::arg("omega_joints"),
           nb::arg("friction"), nb::arg("unactuated"), nb::arg("effort_lower"), nb::arg("effort_upper"),
           nb::arg("model_every"), nb::keep_alive<1, 2>(), nb::keep_alive<1, 3>())
      .def(
          "step",
          [](VelocityController& c, const Eigen::VectorXd& q, const Eigen::VectorXd& v, const Eigen::VectorXd& ref,
             double dt) {
            if (v.size() != c.integral.size() || ref.size() != v.size()) throw std::invalid_argument("v, zeta_ref (nv,)");
            ControlStep out;
            const bool ok = c.step(q, v, ref, dt, out);
            return nb::make_tuple(ok, out.tau, out.tau_requested, out.thrust, mask(out.thrust_saturated),
                                  mask(out.saturated));
          },
          nb::arg("q"), nb::arg("v"), nb::arg("zeta_ref"), nb::arg("dt"),
          "(converged, tau, tau_requested, thrust, thrust_saturated, saturated).")
      .def("reset", &VelocityController::reset)
      .def_rw("integral", &VelocityController::integral);

  nb::class_<Plant>(m, "Plant", "The true UVMS's state and its step.")
      .def(
          "__init__",
          [](Plant* self, Dynamics& d, int ee, int tool, const Eigen::VectorXd& q, const Eigen::VectorXd& v, int method,
             double lag) {
            if (method != 0 && method != 1) throw std::invalid_argument("method: 0 semi-implicit Euler, 1 RK4");
            new (self) Plant(d, ee, tool, q, v, static_cast<Integrator>(method), lag);
          },
          nb::arg("model"), nb::arg("ee_frame"), nb::arg("tool_frame"), nb::arg("q"), nb::arg("v"),
          nb::arg("method"), nb::arg("thruster_lag"), nb::keep_alive<1, 2>())
      .def(
          "step",
          [](Plant& p, const Eigen::VectorXd& tau, const Vector6& f, double dt) {
            if (tau.size() != p.v().size()) throw std::invalid_argument("tau (nv,)");
            p.step(tau, f, dt);
          },
          nb::arg("tau"), nb::arg("wrench"), nb::arg("dt"))
      .def("contact_force", &Plant::contact_force)
      .def("set_state", &Plant::set_state, nb::arg("q"), nb::arg("v"))
      .def_prop_ro("q", [](const Plant& p) { return Eigen::VectorXd(p.q()); })
      .def_prop_ro("v", [](const Plant& p) { return Eigen::VectorXd(p.v()); })
      .def_rw("tau_v", &Plant::tau_v)
      .def(
          "set_contact",
          [](Plant& p, bool enabled, const Eigen::Vector3d& point, const Eigen::Vector3d& normal, double k, double b) {
            p.contact.enabled = enabled;
            p.contact.point = point;
            p.contact.normal = normal;
            p.contact.stiffness = k;
            p.contact.damping = b;
          },
          nb::arg("enabled"), nb::arg("point"), nb::arg("normal"), nb::arg("stiffness"), nb::arg("damping"));

  nb::class_<InnerLoop>(m, "InnerLoop", "The plant steps between two stack updates, as one call.")
      .def(nb::init<Plant&, VelocityController&, double, int, int, double, double>(), nb::arg("plant"),
           nb::arg("controller"), nb::arg("dt"), nb::arg("every_control"), nb::arg("every_record"),
           nb::arg("disturbance_amplitude"), nb::arg("disturbance_frequency"), nb::keep_alive<1, 2>(),
           nb::keep_alive<1, 3>())
      .def(
          "set_sensor",
          [](InnerLoop& l, bool enabled, double sigma, bool filtered, double alpha) {
            l.sensor = SensorModel{};
            l.sensor.enabled = enabled;
            l.sensor.sigma = sigma;
            l.sensor.filtered = filtered;
            l.sensor.alpha = alpha;
          },
          nb::arg("enabled"), nb::arg("sigma"), nb::arg("filtered"), nb::arg("alpha"))
      .def("schedule_contact_change", &InnerLoop::schedule_contact_change, nb::arg("step"), nb::arg("point"),
           nb::arg("stiffness"), nb::arg("damping"))
      .def(
          "begin_step",
          [](InnerLoop& l, long k, Doubles noise) {
            int used = 0;
            const bool changed = l.begin_step(k, noise.data(), static_cast<int>(noise.shape(0)), used);
            if (used != static_cast<int>(noise.shape(0))) throw std::invalid_argument("force sensor: unused noise draws");
            return changed;
          },
          nb::arg("k"), nb::arg("noise"))
      .def_prop_ro("force", [](const InnerLoop& l) {
        return nb::make_tuple(l.sensor.truth, l.sensor.measured, l.sensor.raw);
      }, "(true, measured, raw) force of the last sample [N].")
      .def(
          "advance",
          [](InnerLoop& l, long k0, long k1, long total, const Eigen::VectorXd& zeta_ref, Doubles noise,
             bool check_bounds) {
            RowBlock rows;
            LoopReport rep;
            {
              nb::gil_scoped_release release;
              rep = l.advance(k0, k1, total, zeta_ref, noise.data(), static_cast<int>(noise.shape(0)), check_bounds,
                              rows);
            }
            Eigen::Matrix<int64_t, Eigen::Dynamic, 1> steps(static_cast<Eigen::Index>(rows.steps.size()));
            for (size_t i = 0; i < rows.steps.size(); ++i) steps[static_cast<Eigen::Index>(i)] = rows.steps[i];
            nb::dict out;
            out["next_step"] = rep.next_step;
            out["status"] = rep.status;
            out["contact_change"] = rep.contact_change;
            out["controller_s"] = rep.controller_s;
            out["plant_s"] = rep.plant_s;
            out["sensor_s"] = rep.sensor_s;
            out["steps"] = steps;
            out["q"] = rows.q;
            out["v"] = rows.v;
            out["tau"] = rows.tau;
            out["thrust"] = rows.thrust;
            out["force_true"] = rows.force_true;
            out["force_measured"] = rows.force_measured;
            out["force_raw"] = rows.force_raw;
            return out;
          },
          nb::arg("k0"), nb::arg("k1"), nb::arg("total"), nb::arg("zeta_ref"), nb::arg("noise"),
          nb::arg("check_bounds") = false,
          "Steps k0 .. k1 - 1, then the start of k1: a dict of the report and the recorded rows.")
      .def("set_bounds", &InnerLoop::set_bounds, nb::arg("pose_lower"), nb::arg("pose_upper"),
           nb::arg("speed_limit"));

  nb::class_<CameraObserver>(m, "CameraObserver",
                             "The paper's camera observation (uvms_wbc.scene.Scene.extend) for one camera and target.")
      .def(nb::init<const Eigen::Matrix3d&, const Eigen::Vector3d&, const Eigen::Matrix<double, 6, 6>&,
                    const RowMatrix&, const Eigen::Vector3d&, const Eigen::Vector3d&, const Eigen::Matrix3d&,
                    const Eigen::Vector4d&, double, double, double>(),
           nb::arg("R_E_C"), nb::arg("l_c_E"), nb::arg("twist"), nb::arg("points_I"), nb::arg("normal_I"),
           nb::arg("centroid_I"), nb::arg("R_I_A"), nb::arg("bounds"), nb::arg("z_min"), nb::arg("min_rz"),
           nb::arg("min_area"))
      .def(
          "observe",
          [](const CameraObserver& c, const Eigen::Matrix3d& R_I_E, const Eigen::Vector3d& p_I_E,
             const Eigen::MatrixXd& J_m_E, double a_star, double z_star, bool has_offset,
             const Eigen::Vector2d& offset) {
            if (J_m_E.rows() != 6) throw std::invalid_argument("J_m_E must have 6 rows");
            CameraView v = c.observe(R_I_E, p_I_E, J_m_E, a_star, z_star, has_offset, offset);
            if (v.status != CAMERA_SEEN) return refusal(v, c.z_min());
            return nb::make_tuple(v.status, std::move(v.R_I_C), std::move(v.p_I_C), std::move(v.s),
                                  std::move(v.xy), std::move(v.J_sa), std::move(v.J_image));
          },
          nb::arg("R_I_E"), nb::arg("p_I_E"), nb::arg("J_m_E"), nb::arg("a_star"), nb::arg("z_star"),
          nb::arg("has_offset"), nb::arg("offset"),
          "(0, R_I_C, p_I_C, s, xy, J_sa, J_image) when the target is seen; else (status, message, behind, "
          "outside): the status (camera_status_text), the message naming the points and values, the indices of "
          "the points behind the camera (or whose ray misses A) and of those outside the image.");
  m.def("camera_status_text", &camera_status_text, nb::arg("status"),
        "What a status of CameraObserver.observe means (the one table; '' for an unknown code).");
  m.attr("CAMERA_POINTS_COINCIDE") = static_cast<int>(CAMERA_POINTS_COINCIDE);

  m.def(
      "level_residuals",
      [](nb::sequence levels, Doubles zeta) {
        // each level's ||J zeta - clip(J zeta, lower, upper)|| (uvms_wbc.solvers.Level: J (m, n), lower, upper (m,)),
        // by the one kernel (cpp/level_residual.hpp)
        using Matrix = nb::ndarray<const double, nb::ndim<2>, nb::device::cpu>;
        using Vector = nb::ndarray<const double, nb::ndim<1>, nb::device::cpu>;
        const size_t count = nb::len(levels), n = zeta.shape(0);
        Eigen::VectorXd out(static_cast<Eigen::Index>(count));
        size_t k = 0;
        for (nb::handle level : levels) {
          const auto J = nb::cast<Matrix>(level.attr("J"));
          const auto lower = nb::cast<Vector>(level.attr("lower"));
          const auto upper = nb::cast<Vector>(level.attr("upper"));
          const size_t m = J.shape(0);
          if (J.shape(1) != n || lower.shape(0) != m || upper.shape(0) != m)
            throw std::invalid_argument("level_residuals: a level's J is not (m, len(zeta)) or its bounds not (m,)");
          out[static_cast<Eigen::Index>(k++)] =
              level_residual_norm(J, lower, upper, zeta, static_cast<long>(m), static_cast<long>(n));
        }
        return out;
      },
      nb::arg("levels"), nb::arg("zeta"),
      "Each level's residual ||w||, w = J zeta - clip(J zeta, lower, upper), as the record keeps it.");
}
