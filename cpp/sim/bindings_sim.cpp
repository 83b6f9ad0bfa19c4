// Python bindings of the compiled plant and inner loop (module uvms_wbc._sim).
#include <nanobind/eigen/dense.h>
#include <nanobind/nanobind.h>
#include <nanobind/ndarray.h>
#include <nanobind/stl/string.h>
#include <nanobind/stl/tuple.h>

#include <algorithm>
#include <cmath>
#include <limits>
#include <string>
#include <utility>
#include <tuple>

#include "../error_translator.hpp"
#include "../errors.hpp"
#include "allocation.hpp"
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


std::vector<HydroElement> elements(Ints joint, Stack3 action, Stack3 added, Stack2 lin, Stack2 quad) {
  const size_t ne = joint.shape(0);
  auto fits = [ne](size_t n0, size_t n1, size_t n2) { return n0 == ne && n1 == 6 && n2 == 6; };
  if (!fits(action.shape(0), action.shape(1), action.shape(2)) || !fits(added.shape(0), added.shape(1), added.shape(2)) ||
      lin.shape(0) != ne || lin.shape(1) != 6 || quad.shape(0) != ne || quad.shape(1) != 6)
    throw ShapeError("hydrodynamic elements: joint (ne,), action and added mass (ne, 6, 6), damping (ne, 6)");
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
    check_finite_array(out[e].action, "Dynamics: hydrodynamic element " + std::to_string(e) + "'s action matrix");
    check_finite_array(out[e].added_mass, "Dynamics: hydrodynamic element " + std::to_string(e) + "'s added mass");
    check_finite_array(out[e].linear_damping, "Dynamics: hydrodynamic element " + std::to_string(e) + "'s damping");
    check_finite_array(out[e].quadratic_damping, "Dynamics: hydrodynamic element " + std::to_string(e) + "'s damping");
  }
  return out;
}

Mask mask(const BoolArray& a) { return a.matrix(); }

Eigen::Map<const Eigen::VectorXd> as_vector(const Doubles& x) {
  return {x.data(), static_cast<Eigen::Index>(x.shape(0))};
}

// The most steps one InnerLoop.advance call runs (1000 s at 1 kHz): a caller loops over longer runs, and a
// wrong count (10**12) is refused instead of running for days or allocating its rows.
constexpr long kMaxAdvanceSteps = 1000000;
// The most iterations a BVLS or an allocator may be given (as the cascade's MAX_ITER_LIMIT).
constexpr long long kMaxIterations = 1000000;
// The longest Plant.step [s]: a step of the 1 kHz plant longer than a second is no simulation step.
constexpr double kMaxPlantStep = 1.0;

// A configuration and a velocity of `d`'s sizes, finite.
void check_state(const Dynamics& d, const Eigen::VectorXd& q, const Eigen::VectorXd& v, const std::string& where) {
  check_size(q, d.nq(), where + ": q");
  check_finite_array(q, where + ": q");
  check_size(v, d.nv(), where + ": v");
  check_finite_array(v, where + ": v");
}

void check_frame(const Dynamics& d, int id, const std::string& where) {
  if (id < 0 || id >= d.nframes())
    throw ParameterError(where + ": frame id " + std::to_string(id) + " is not in the model (0 to " +
                         std::to_string(d.nframes() - 1) + ")");
}

// A plant state that stopped being finite: the error names the step and the first channel (q or v) that did.
void check_plant_state(const Eigen::VectorXd& q, const Eigen::VectorXd& v, const std::string& where) {
  check_finite_array(v, where + ": the velocity became non-finite: v");
  check_finite_array(q, where + ": the configuration became non-finite: q");
}

}  // namespace

void bind_camera(nb::module_& m);   // bindings_camera.cpp
void bind_levels(nb::module_& m);   // bindings_levels.cpp
void bind_frames(nb::module_& m);   // bindings_frames.cpp

NB_MODULE(_sim, m) {
  register_error_translator();
  m.doc() = "uvms_wbc's compiled plant: UVMS dynamics on Pinocchio, plant step, velocity controller, thrust "
            "allocation and the 1 kHz inner loop.";

  nb::class_<Dynamics>(m, "Dynamics", "M(q) and n(q, v) of a UVMS (rigid body + hydrodynamics + joint friction).")
      .def(
          "__init__",
          [](Dynamics* self, const std::string& model, const std::string& water, Ints joint, Stack3 action,
             Stack3 added, Stack2 lin, Stack2 quad, const Eigen::VectorXd& friction, bool damping, bool friction_on) {
            check_finite_array(friction, "Dynamics: friction");
            std::vector<HydroElement> el = elements(joint, action, added, lin, quad);
            try {
              new (self) Dynamics(model, water, std::move(el), friction, damping, friction_on);
            } catch (const std::invalid_argument&) {
              throw;
            } catch (const std::exception& e) {   // the archive reader's errors on a string that is not a model
              throw ParameterError(std::string("Dynamics: model and water must be serialized Pinocchio models (") +
                                   e.what() + ")");
            }
          },
          nb::arg("model"), nb::arg("water"), nb::arg("joint"), nb::arg("action"), nb::arg("added_mass"),
          nb::arg("linear_damping"), nb::arg("quadratic_damping"), nb::arg("friction"), nb::arg("damping"),
          nb::arg("friction_on"))
      .def_prop_ro("nq", &Dynamics::nq)
      .def_prop_ro("nv", &Dynamics::nv)
      .def(
          "compute",
          [](Dynamics& d, const Eigen::VectorXd& q, const Eigen::VectorXd& v) {
            check_state(d, q, v, "Dynamics.compute");
            Eigen::MatrixXd M;
            Eigen::VectorXd n;
            d.compute(q, v, M, n);
            return nb::make_tuple(M, n);
          },
          nb::arg("q"), nb::arg("v"), "(M, n) at (q, v).")
      .def(
          "frame",
          [](Dynamics& d, const Eigen::VectorXd& q, int id) {
            check_size(q, d.nq(), "Dynamics.frame: q");
            check_finite_array(q, "Dynamics.frame: q");
            check_frame(d, id, "Dynamics.frame");
            d.kinematics(q);
            FrameState s;
            d.frame(id, s);
            return nb::make_tuple(Eigen::Vector3d(s.position), Eigen::MatrixXd(s.jacobian));
          },
          nb::arg("q"), nb::arg("frame"), "(origin in I, LOCAL_WORLD_ALIGNED Jacobian (6, nv)) of a frame at q.")
      .def(
          "pose",
          [](const Dynamics& d, const Eigen::VectorXd& q) {
            check_size(q, d.nq(), "Dynamics.pose: q");
            check_finite_array(q, "Dynamics.pose: q");
            return d.pose(q);
          },
          nb::arg("q"), "eta = [position, roll, pitch, yaw, joint angles] (nv,) of q.");

  nb::class_<Allocator>(m, "Allocator", "Thrust allocation within limits (pseudo-inverse, else BVLS).")
      .def(
          "__init__",
          [](Allocator* self, Eigen::MatrixXd matrix, Eigen::MatrixXd inverse, Eigen::VectorXd lo, Eigen::VectorXd hi,
             double eps, double sat_tol, double tol, int max_iter) {
            const Eigen::Index k = matrix.cols();
            if (matrix.rows() != 6 || k < 1 || inverse.rows() != k || inverse.cols() != 6)
              throw ShapeError("Allocator: the thrust map must be (6, k) with k >= 1 and its inverse (k, 6)");
            check_size(lo, k, "Allocator: min_thrust");
            check_size(hi, k, "Allocator: max_thrust");
            check_finite_array(matrix, "Allocator: matrix");
            check_finite_array(inverse, "Allocator: inverse");
            // +-inf limits: an unlimited thruster
            if (lo.hasNaN() || hi.hasNaN()) throw NonFiniteError("Allocator: a thrust limit is NaN");
            if (!(lo.array() < hi.array()).all() || (lo.array() == INFINITY).any() || (hi.array() == -INFINITY).any())
              throw ParameterError("Allocator: min_thrust < max_thrust needed (no +inf lower or -inf upper limit)");
            check_non_negative(eps, "Allocator: eps");
            check_non_negative(sat_tol, "Allocator: sat_tol");
            check_non_negative(tol, "Allocator: tol");
            check_count(max_iter, 1, kMaxIterations, "Allocator: max_iter");
            new (self) Allocator(std::move(matrix), std::move(inverse), std::move(lo), std::move(hi), eps, sat_tol,
                                 tol, max_iter);
          },
           nb::arg("matrix"), nb::arg("inverse"), nb::arg("min_thrust"), nb::arg("max_thrust"), nb::arg("eps"),
           nb::arg("sat_tol"), nb::arg("tol"), nb::arg("max_iter"))
      .def(
          "allocate",
          [](const Allocator& a, const Eigen::Matrix<double, 6, 1>& tau) {
            check_finite_array(tau, "Allocator.allocate: wrench");
            Eigen::VectorXd thrust;
            BoolArray sat;
            const bool ok = a.allocate(tau, thrust, sat);
            if (!thrust.allFinite())
              throw NonFiniteError("Allocator.allocate: the thrusts overflow for this wrench (|wrench| up to " +
                                   number_text(tau.cwiseAbs().maxCoeff()) + "): far beyond any thruster's range");
            return nb::make_tuple(thrust, mask(sat), ok);
          },
          nb::arg("wrench"), "(thrust (k,), saturated (k,), converged).");

  m.def(
      "bounded_least_squares",
      [](const Eigen::MatrixXd& A, const Eigen::VectorXd& b, const Eigen::VectorXd& lo, const Eigen::VectorXd& hi,
         double tol, int max_iter) {
        if (A.rows() < 1 || A.cols() < 1 || b.size() != A.rows() || lo.size() != A.cols() || hi.size() != A.cols())
          throw ShapeError("bounded_least_squares: A (m, n) with m, n >= 1, b (m,) and bounds (n,), got A (" +
                           std::to_string(A.rows()) + ", " + std::to_string(A.cols()) + "), b (" +
                           std::to_string(b.size()) + ",), bounds (" + std::to_string(lo.size()) + ",), (" +
                           std::to_string(hi.size()) + ",)");
        check_finite_array(A, "bounded_least_squares: A");
        check_finite_array(b, "bounded_least_squares: b");
        if (lo.hasNaN() || hi.hasNaN()) throw NonFiniteError("bounded_least_squares: a bound is NaN");
        if (!(lo.array() < hi.array()).all())
          throw ParameterError("bounded_least_squares: bounds must have lower < upper");
        check_non_negative(tol, "bounded_least_squares: tol");
        check_count(max_iter, 1, kMaxIterations, "bounded_least_squares: max_iter");
        Eigen::VectorXd x;
        const BvlsResult r = bounded_least_squares(A, b, lo, hi, tol, max_iter, x);
        return nb::make_tuple(x, r.status, r.iterations, r.optimality);
      },
      nb::arg("A"), nb::arg("b"), nb::arg("lower"), nb::arg("upper"), nb::arg("tol"), nb::arg("max_iter"),
      "min ||A x - b||^2 within bounds: (x, status, iterations, optimality), statuses as scipy's bvls.");

  nb::class_<VelocityController>(m, "VelocityController", "The velocity controller with allocation.")
      .def(
          "__init__",
          [](VelocityController* self, Dynamics& d, const Allocator& a, Eigen::VectorXd kp, Eigen::VectorXd ki,
             double omega, Eigen::VectorXd friction, Eigen::MatrixXd U, Eigen::VectorXd lo, Eigen::VectorXd hi,
             int model_every) {
            check_size(kp, d.nv(), "VelocityController: kp");
            check_size(ki, d.nv(), "VelocityController: ki");
            for (const auto& [x, name] : {std::pair<const Eigen::VectorXd&, const char*>{kp, "kp"}, {ki, "ki"}})
              if (!(x.array() >= 0.0).all() || !x.allFinite())
                throw ParameterError(std::string("VelocityController: ") + name + " must be finite gains >= 0");
            check_non_negative(omega, "VelocityController: omega_joints");
            check_finite_array(friction, "VelocityController: friction");
            check_finite_array(U, "VelocityController: unactuated");
            if (lo.hasNaN() || hi.hasNaN()) throw NonFiniteError("VelocityController: an effort limit is NaN");
            check_count(model_every, 1, kMaxIterations, "VelocityController: model_every");
            new (self) VelocityController(d, a, std::move(kp), std::move(ki), omega, std::move(friction), std::move(U),
                                          std::move(lo), std::move(hi), model_every);
          },
           nb::arg("model"), nb::arg("allocator"), nb::arg("kp"), nb::arg("ki"), nb::arg("omega_joints"),
           nb::arg("friction"), nb::arg("unactuated"), nb::arg("effort_lower"), nb::arg("effort_upper"),
           nb::arg("model_every"), nb::keep_alive<1, 2>(), nb::keep_alive<1, 3>())
      .def(
          "step",
          [](VelocityController& c, const Eigen::VectorXd& q, const Eigen::VectorXd& v, const Eigen::VectorXd& ref,
             double dt) {
            const Eigen::Index nv = c.integral.size();
            check_size(q, c.model().nq(), "VelocityController.step: q");
            check_finite_array(q, "VelocityController.step: q");
            check_size(v, nv, "VelocityController.step: v");
            check_finite_array(v, "VelocityController.step: v");
            check_size(ref, nv, "VelocityController.step: zeta_ref");
            check_finite_array(ref, "VelocityController.step: zeta_ref");
            check_positive(dt, "VelocityController.step: dt");
            ControlStep out;
            const bool ok = c.step(q, v, ref, dt, out);
            return nb::make_tuple(ok, out.tau, out.tau_requested, out.thrust, mask(out.thrust_saturated),
                                  mask(out.saturated));
          },
          nb::arg("q"), nb::arg("v"), nb::arg("zeta_ref"), nb::arg("dt"),
          "(converged, tau, tau_requested, thrust, thrust_saturated, saturated).")
      .def("reset", &VelocityController::reset)
      .def_prop_rw(
          "integral", [](const VelocityController& c) { return Eigen::VectorXd(c.integral); },
          [](VelocityController& c, const Eigen::VectorXd& x) {
            check_size(x, c.integral.size(), "VelocityController.integral");
            check_finite_array(x, "VelocityController.integral");
            c.integral = x;
          });

  nb::class_<Plant>(m, "Plant", "The true UVMS's state and its step.")
      .def(
          "__init__",
          [](Plant* self, Dynamics& d, int ee, int tool, const Eigen::VectorXd& q, const Eigen::VectorXd& v, int method,
             double lag) {
            if (method != 0 && method != 1) throw ParameterError("Plant: method 0 (semi-implicit Euler) or 1 (RK4)");
            check_non_negative(lag, "Plant: thruster_lag");
            check_state(d, q, v, "Plant");
            check_frame(d, ee, "Plant: ee_frame");
            if (tool != -1) check_frame(d, tool, "Plant: tool_frame (-1: none)");
            new (self) Plant(d, ee, tool, q, v, static_cast<Integrator>(method), lag);
          },
          nb::arg("model"), nb::arg("ee_frame"), nb::arg("tool_frame"), nb::arg("q"), nb::arg("v"),
          nb::arg("method"), nb::arg("thruster_lag"), nb::keep_alive<1, 2>())
      .def(
          "step",
          [](Plant& p, const Eigen::VectorXd& tau, const Vector6& f, double dt) {
            check_size(tau, p.v().size(), "Plant.step: tau");
            check_finite_array(tau, "Plant.step: tau");
            check_finite_array(f, "Plant.step: wrench");
            check_positive(dt, "Plant.step: dt");
            if (dt > kMaxPlantStep)
              throw ParameterError("Plant.step: dt = " + number_text(dt) + " s is longer than a plant step can be (" +
                                   number_text(kMaxPlantStep) + " s)");
            const Eigen::VectorXd q0 = p.q(), v0 = p.v();
            const Vector6 tau_v0 = p.tau_v;
            p.step(tau, f, dt);
            if (!p.finite()) {   // put the state back, so the plant stays usable, and say where it broke
              const Eigen::VectorXd q1 = p.q(), v1 = p.v();
              p.set_state(q0, v0);
              p.tau_v = tau_v0;
              check_plant_state(q1, v1, "Plant.step (dt = " + number_text(dt) + " s)");
            }
          },
          nb::arg("tau"), nb::arg("wrench"), nb::arg("dt"))
      .def("contact_force", &Plant::contact_force)
      .def(
          "set_state",
          [](Plant& p, const Eigen::VectorXd& q, const Eigen::VectorXd& v) {
            check_size(q, p.q().size(), "Plant.set_state: q");
            check_finite_array(q, "Plant.set_state: q");
            check_size(v, p.v().size(), "Plant.set_state: v");
            check_finite_array(v, "Plant.set_state: v");
            p.set_state(q, v);
          },
          nb::arg("q"), nb::arg("v"))
      .def_prop_ro("q", [](const Plant& p) { return Eigen::VectorXd(p.q()); })
      .def_prop_ro("v", [](const Plant& p) { return Eigen::VectorXd(p.v()); })
      .def_prop_rw(
          "tau_v", [](const Plant& p) { return Vector6(p.tau_v); },
          [](Plant& p, const Vector6& w) {
            check_finite_array(w, "Plant.tau_v");
            p.tau_v = w;
          })
      .def(
          "set_contact",
          [](Plant& p, bool enabled, const Eigen::Vector3d& point, const Eigen::Vector3d& normal, double k, double b) {
            check_finite_array(point, "Plant.set_contact: point");
            check_finite_array(normal, "Plant.set_contact: normal");
            check_non_negative(k, "Plant.set_contact: stiffness");
            check_non_negative(b, "Plant.set_contact: damping");
            p.contact.enabled = enabled;
            p.contact.point = point;
            p.contact.normal = normal;
            p.contact.stiffness = k;
            p.contact.damping = b;
          },
          nb::arg("enabled"), nb::arg("point"), nb::arg("normal"), nb::arg("stiffness"), nb::arg("damping"));

  nb::class_<InnerLoop>(m, "InnerLoop", "The plant steps between two stack updates, as one call.")
      .def(
          "__init__",
          [](InnerLoop* self, Plant& p, VelocityController& c, double dt, int every_control, int every_record,
             double amplitude, double frequency) {
            if (c.integral.size() != p.v().size())
              throw ShapeError("InnerLoop: the controller and the plant are not of the same robot (nv)");
            check_positive(dt, "InnerLoop: dt");
            check_count(every_control, 1, kMaxAdvanceSteps, "InnerLoop: every_control");
            check_count(every_record, 1, kMaxAdvanceSteps, "InnerLoop: every_record");
            check_finite_number(amplitude, "InnerLoop: disturbance_amplitude");
            check_finite_number(frequency, "InnerLoop: disturbance_frequency");
            new (self) InnerLoop(p, c, dt, every_control, every_record, amplitude, frequency);
          },
          nb::arg("plant"),
           nb::arg("controller"), nb::arg("dt"), nb::arg("every_control"), nb::arg("every_record"),
           nb::arg("disturbance_amplitude"), nb::arg("disturbance_frequency"), nb::keep_alive<1, 2>(),
           nb::keep_alive<1, 3>())
      .def(
          "set_sensor",
          [](InnerLoop& l, bool enabled, double sigma, bool filtered, double alpha) {
            check_non_negative(sigma, "InnerLoop.set_sensor: sigma");
            if (!(alpha >= 0.0 && alpha <= 1.0))
              throw ParameterError("InnerLoop.set_sensor: alpha must be in [0, 1], got " + number_text(alpha));
            l.sensor = SensorModel{};
            l.sensor.enabled = enabled;
            l.sensor.sigma = sigma;
            l.sensor.filtered = filtered;
            l.sensor.alpha = alpha;
          },
          nb::arg("enabled"), nb::arg("sigma"), nb::arg("filtered"), nb::arg("alpha"))
      .def(
          "schedule_contact_change",
          [](InnerLoop& l, long step, const Eigen::Vector3d& point, double stiffness, double damping) {
            check_count(step, -1, std::numeric_limits<long>::max(),
                        "InnerLoop.schedule_contact_change: step (-1: none)");
            check_finite_array(point, "InnerLoop.schedule_contact_change: point");
            check_non_negative(stiffness, "InnerLoop.schedule_contact_change: stiffness");
            check_non_negative(damping, "InnerLoop.schedule_contact_change: damping");
            l.schedule_contact_change(step, point, stiffness, damping);
          },
          nb::arg("step"), nb::arg("point"), nb::arg("stiffness"), nb::arg("damping"))
      .def(
          "begin_step",
          [](InnerLoop& l, long k, Doubles noise) {
            check_count(k, 0, std::numeric_limits<long>::max(), "InnerLoop.begin_step: k");
            check_finite_array(as_vector(noise), "InnerLoop.begin_step: noise");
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
            check_count(k0, 0, std::numeric_limits<long>::max(), "InnerLoop.advance: k0");
            check_count(k1, k0, k0 + kMaxAdvanceSteps, "InnerLoop.advance: k1 (k0 <= k1 <= k0 + " +
                        std::to_string(kMaxAdvanceSteps) + " steps per call)");
            check_count(total, k1, std::numeric_limits<long>::max(), "InnerLoop.advance: total (>= k1)");
            check_size(zeta_ref, l.plant().v().size(), "InnerLoop.advance: zeta_ref");
            check_finite_array(zeta_ref, "InnerLoop.advance: zeta_ref");
            check_finite_array(as_vector(noise), "InnerLoop.advance: noise");
            RowBlock rows;
            LoopReport rep;
            {
              nb::gil_scoped_release release;
              rep = l.advance(k0, k1, total, zeta_ref, noise.data(), static_cast<int>(noise.shape(0)), check_bounds,
                              rows);
            }
            nb::list steps;
            for (long k : rows.steps) steps.append(k);
            const std::vector<double> values = rows.packed(l.dt(), zeta_ref);   // one buffer, the record's rows
            nb::dict out;
            out["next_step"] = rep.next_step;
            out["status"] = rep.status;
            out["contact_change"] = rep.contact_change;
            out["controller_s"] = rep.controller_s;
            out["plant_s"] = rep.plant_s;
            out["sensor_s"] = rep.sensor_s;
            out["steps"] = steps;
            out["widths"] = nb::make_tuple(rows.q.cols(), rows.v.cols(), rows.tau.cols(), rows.thrust.cols());
            out["rows"] = nb::bytes(reinterpret_cast<const char*>(values.data()), values.size() * sizeof(double));
            return out;
          },
          nb::arg("k0"), nb::arg("k1"), nb::arg("total"), nb::arg("zeta_ref"), nb::arg("noise"),
          nb::arg("check_bounds") = false,
          "Steps k0 .. k1 - 1, then the start of k1: a dict of the report and the recorded rows: steps (their "
          "plant steps, a list), widths (of q, v, tau, thrust) and rows, the float64 bytes of the rows one after "
          "the other, each t [s], q, v, zeta_ref, tau, thrust, force_true, force_measured, force_raw.")
      .def(
          "set_bounds",
          [](InnerLoop& l, Eigen::VectorXd lo, Eigen::VectorXd hi, Eigen::VectorXd speed) {
            if (lo.hasNaN() || hi.hasNaN() || speed.hasNaN())
              throw NonFiniteError("InnerLoop.set_bounds: a bound is NaN");
            l.set_bounds(std::move(lo), std::move(hi), std::move(speed));
          },
          nb::arg("pose_lower"), nb::arg("pose_upper"), nb::arg("speed_limit"));

  bind_camera(m);
  bind_levels(m);
  bind_frames(m);

}
