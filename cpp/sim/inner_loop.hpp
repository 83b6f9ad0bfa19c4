// The closed loop's work between two stack updates as one call (uvms_wbc.sim.simulator.Simulation.run):
// per plant step k, at the control rate the force sensor sample (true force, given noise, gain, low-pass) and
// the velocity controller with allocation, at the record rate a row, then the plant step under tau, the
// contact and the disturbance f_d(t), and the finiteness check.
#pragma once

#include <Eigen/Dense>
#include <string>
#include <vector>

#include "plant.hpp"
#include "velocity_controller.hpp"

namespace uvms_wbc {

// uvms_wbc.force_sensor.ForceSensor's arithmetic; the noise draws come from the caller (its generator).
struct SensorModel {
  bool enabled = false;
  double sigma = 0.0;                 // [N] noise standard deviation (0: no draw)
  bool filtered = false;
  double alpha = 0.0;                 // low-pass gain per sample
  bool has_state = false;
  double state = 0.0;
  double raw = NAN, measured = 0.0, truth = 0.0;
};

struct RowBlock {
  std::vector<long> steps;
  Eigen::MatrixXd q, v, tau, thrust;  // one row per recorded step
  Eigen::VectorXd force_true, force_measured, force_raw;
  // Row after row: t = step * dt [s], q, v, zeta_ref, tau, thrust, force_true, force_measured, force_raw (the
  // record's order, uvms_wbc.sim.run_record.PACKED).
  std::vector<double> packed(double dt, const Eigen::VectorXd& zeta_ref) const;
};

struct LoopReport {
  long next_step;          // the step the call stopped at (k1, or the failed step + 1)
  int status;              // 0 ok, 1 state not finite after step next_step - 1, 2 allocation did not converge,
                           // 3 a pose or velocity bound exceeded at the end (checked on request)
  long contact_change = -1;   // the step the contact change was applied at, -1 if not in this call
  double controller_s = 0.0, plant_s = 0.0, sensor_s = 0.0;   // wall time by stage [s]
};

class InnerLoop {
 public:
  InnerLoop(Plant& plant, VelocityController& controller, double dt, int every_control, int every_record,
            double disturbance_amplitude, double disturbance_frequency);
  SensorModel sensor;
  // The contact change (uvms_wbc.contact.ContactChange) at the start of step `step`: the plane's new point,
  // stiffness and damping.
  void schedule_contact_change(long step, const Eigen::Vector3d& point, double stiffness, double damping);
  // The start of step k before the stack: the contact change if due, the sensor sample on a control step
  // (consuming one noise draw when sigma > 0). Returns whether the contact changed.
  bool begin_step(long k, const double* noise, int count, int& used);
  // The bounds of uvms_wbc.sim.simulator.Simulation._check: pose (nv,) and |v| limits (nv,).
  void set_bounds(Eigen::VectorXd pose_lower, Eigen::VectorXd pose_upper, Eigen::VectorXd speed_limit);
  // Steps k0 .. k1 - 1 after the stack step at k0 under zeta_ref, then begin_step(k1) when k1 < total, then the
  // bounds at the state reached when check_bounds. noise: the draws for the samples in (k0, min(k1, total - 1)].
  LoopReport advance(long k0, long k1, long total, const Eigen::VectorXd& zeta_ref, const double* noise, int count,
                     bool check_bounds, RowBlock& rows);
  ControlStep last;        // the last control step
  const Plant& plant() const { return plant_; }
  double dt() const { return dt_; }   // the plant step [s]

 private:
  void sample(const double* noise, int count, int& used);
  Plant& plant_;
  VelocityController& controller_;
  double dt_, amplitude_, frequency_;
  int every_control_, every_record_;
  Eigen::VectorXd pose_lo_, pose_hi_, speed_;
  long change_step_ = -1;
  Eigen::Vector3d change_point_;
  double change_stiffness_ = 0.0, change_damping_ = 0.0;
};

}  // namespace uvms_wbc
