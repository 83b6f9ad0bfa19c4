#include "plant.hpp"

#include <stdexcept>

namespace uvms_wbc {

double ContactPlane::normal_force(const Eigen::Vector3d& p, const Eigen::Vector3d& pd) const {
  if (!enabled) return 0.0;
  const double x = (p - point).dot(normal);
  if (x <= 0.0) return 0.0;
  const double xdot = pd.dot(normal);
  return std::max(0.0, damping * xdot + stiffness * x);
}

Plant::Plant(Dynamics& model, int ee_frame, int tool_frame, Eigen::VectorXd q, Eigen::VectorXd v, Integrator m,
             double lag)
    : method(m), thruster_lag(lag), model_(model), ee_(ee_frame), tool_(tool_frame) {
  if (model.friction_on()) throw std::invalid_argument("the plant's model must have its joint friction off");
  if (ee_frame < 0 || ee_frame >= model.nframes() || tool_frame >= model.nframes())
    throw std::invalid_argument("end-effector or tool frame id out of range");
  F_ = Eigen::VectorXd::Zero(model.nv());
  F_.tail(model.nv() - 6) = model.joint_friction();
  set_state(q, v);
}

void Plant::set_state(const Eigen::VectorXd& q, const Eigen::VectorXd& v) {
  if (q.size() != model_.nq() || v.size() != model_.nv()) throw std::invalid_argument("q (nq,) and v (nv,)");
  q_ = q;
  v_ = v;
  prepared_ = false;
}

void Plant::evaluate(const Eigen::VectorXd& q, const Eigen::VectorXd& v) {
  model_.compute(q, v, M_, n0_);
  model_.frame(ee_, ee_state_);
  if (tool_ >= 0 && contact.enabled) model_.frame(tool_, tool_state_);
}

void Plant::prepare() {
  if (prepared_) return;
  evaluate(q_, v_);
  prepared_ = true;
}

double Plant::contact_force() {
  if (!contact.enabled || tool_ < 0) return 0.0;
  prepare();
  const Eigen::Vector3d pd = tool_state_.jacobian.topRows<3>() * v_;
  return contact.normal_force(tool_state_.position, pd);
}

Vector6 Plant::contact_wrench(const Eigen::VectorXd& v) const {
  Vector6 w = Vector6::Zero();
  if (!contact.enabled || tool_ < 0) return w;
  const Eigen::Vector3d p = tool_state_.position;
  const Eigen::Vector3d pd = tool_state_.jacobian.topRows<3>() * v;
  const Eigen::Vector3d F = -contact.normal_force(p, pd) * contact.normal;
  const Eigen::Vector3d r = p - ee_state_.position;
  w.head<3>() = F;
  w.tail<3>() = r.cross(F);
  return w;
}

Eigen::VectorXd Plant::accel(const Eigen::VectorXd& q, const Eigen::VectorXd& v, const Eigen::VectorXd& tau,
                             const Vector6& f_other) {
  evaluate(q, v);
  Eigen::VectorXd n = n0_;
  n.tail(n.size() - 6) += (F_.tail(n.size() - 6).array() * v.tail(n.size() - 6).array()).matrix();
  const Vector6 f = contact_wrench(v) + f_other;
  Eigen::VectorXd rhs = tau - n;
  rhs.noalias() += ee_state_.jacobian.transpose() * f;
  return M_.partialPivLu().solve(rhs);
}

void Plant::step(const Eigen::VectorXd& tau_in, const Vector6& f_other, double dt) {
  Eigen::VectorXd tau = tau_in;
  if (thruster_lag > 0.0) {
    tau_v += (dt / (thruster_lag + dt)) * (tau_in.head<6>() - tau_v);
    tau.head<6>() = tau_v;
  } else {
    tau_v = tau_in.head<6>();
  }
  if (method == Integrator::rk4) {
    const Eigen::VectorXd q = q_, v = v_;
    const Eigen::VectorXd a1 = accel(q, v, tau, f_other);
    const Eigen::VectorXd v2 = v + 0.5 * dt * a1;
    const Eigen::VectorXd q2 = model_.integrate(q, 0.5 * dt * v);
    const Eigen::VectorXd a2 = accel(q2, v2, tau, f_other);
    const Eigen::VectorXd v3 = v + 0.5 * dt * a2;
    const Eigen::VectorXd q3 = model_.integrate(q, 0.5 * dt * v2);
    const Eigen::VectorXd a3 = accel(q3, v3, tau, f_other);
    const Eigen::VectorXd v4 = v + dt * a3;
    const Eigen::VectorXd q4 = model_.integrate(q, dt * v3);
    const Eigen::VectorXd a4 = accel(q4, v4, tau, f_other);
    q_ = model_.integrate(q, dt / 6.0 * (v + 2.0 * v2 + 2.0 * v3 + v4));
    v_ = v + dt / 6.0 * (a1 + 2.0 * a2 + 2.0 * a3 + a4);
    prepared_ = false;
    return;
  }
  prepare();
  const Vector6 f = contact_wrench(v_) + f_other;
  Eigen::VectorXd rhs = tau - n0_;
  rhs -= (F_.array() * v_.array()).matrix();
  rhs.noalias() += ee_state_.jacobian.transpose() * f;
  M_.diagonal() += dt * F_;
  v_ += dt * M_.partialPivLu().solve(rhs);
  q_ = model_.integrate(q_, v_ * dt);
  prepared_ = false;
}

}  // namespace uvms_wbc
