// One plant step of uvms_wbc.sim.plant.Plant: the semi-implicit Euler step with the joint friction taken
// implicitly (or the RK4 reference step), the thrusters' first-order lag, and the external wrench on E: the
// contact spring-damper of uvms_wbc.contact (force and moment about E, in I) plus a given wrench.
#pragma once

#include <Eigen/Dense>

#include "dynamics.hpp"

namespace uvms_wbc {

// A compliant plane (uvms_wbc.contact.ContactPlane): normal into the wall, in I.
struct ContactPlane {
  bool enabled = false;
  Eigen::Vector3d point = Eigen::Vector3d::Zero(), normal = Eigen::Vector3d::UnitX();
  double stiffness = 0.0, damping = 0.0;
  // normal force magnitude [N] (>= 0) on a tip at p moving at pd
  double normal_force(const Eigen::Vector3d& p, const Eigen::Vector3d& pd) const;
};

enum class Integrator { semi_implicit_euler = 0, rk4 = 1 };

class Plant {
 public:
  // model: the true model with joint friction off (its friction vector is the plant's F); ee, tool: frame ids
  // (tool < 0: none, no contact possible).
  Plant(Dynamics& model, int ee_frame, int tool_frame, Eigen::VectorXd q, Eigen::VectorXd v, Integrator method,
        double thruster_lag);
  // Advance by dt [s] under tau (nv,) held over the step and the wrench f_other (6,) on E in I, plus the
  // contact's when the plane is enabled.
  void step(const Eigen::VectorXd& tau, const Vector6& f_other, double dt);
  // The true normal contact force [N] at the current state (0 without a plane).
  double contact_force();
  void set_state(const Eigen::VectorXd& q, const Eigen::VectorXd& v);
  const Eigen::VectorXd& q() const { return q_; }
  const Eigen::VectorXd& v() const { return v_; }
  bool finite() const { return q_.allFinite() && v_.allFinite(); }
  Eigen::VectorXd pose() const { return model_.pose(q_); }
  Vector6 tau_v = Vector6::Zero();   // wrench the thrusters deliver now, in B
  ContactPlane contact;
  Integrator method;
  double thruster_lag;
  // The dynamics and frames at the current state (once per state: the next step and contact_force reuse them).
  void prepare();

 private:
  void evaluate(const Eigen::VectorXd& q, const Eigen::VectorXd& v);   // the same at any state
  Vector6 contact_wrench(const Eigen::VectorXd& v) const;   // on E's origin, in I, from the frames
  Eigen::VectorXd accel(const Eigen::VectorXd& q, const Eigen::VectorXd& v, const Eigen::VectorXd& tau,
                        const Vector6& f_other);    // RK4: explicit friction
  Dynamics& model_;
  int ee_, tool_;
  Eigen::VectorXd q_, v_, F_;      // F_: (nv,) viscous friction, zero on the vehicle
  Eigen::MatrixXd M_;
  Eigen::VectorXd n0_;
  FrameState ee_state_, tool_state_;
  bool prepared_ = false;
};

}  // namespace uvms_wbc
