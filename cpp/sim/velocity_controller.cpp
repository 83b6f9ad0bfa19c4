#include "velocity_controller.hpp"

#include <stdexcept>

namespace uvms_wbc {

VelocityController::VelocityController(Dynamics& model, const Allocator& allocator, Eigen::VectorXd kp,
                                       Eigen::VectorXd ki, double omega_joints, Eigen::VectorXd friction,
                                       Eigen::MatrixXd unactuated, Eigen::VectorXd effort_lower,
                                       Eigen::VectorXd effort_upper, int model_every)
    : integral(Eigen::VectorXd::Zero(model.nv())), model_(model), allocator_(allocator), kp_(std::move(kp)),
      ki_(std::move(ki)), friction_(std::move(friction)), eff_lo_(std::move(effort_lower)),
      eff_hi_(std::move(effort_upper)), omega_q_(omega_joints), U_(std::move(unactuated)),
      model_every_(model_every) {
  const int nv = model.nv();
  if (model.friction_on()) throw std::invalid_argument("the controller's model must have its joint friction off");
  if (kp_.size() != nv || ki_.size() != nv || friction_.size() != nv - 6 || eff_lo_.size() != nv - 6 ||
      eff_hi_.size() != nv - 6 || (U_.size() > 0 && U_.rows() != 6))
    throw std::invalid_argument("velocity controller: gains (nv,), friction and effort limits (nv - 6,), U (6, m)");
  if (model_every_ < 1) throw std::invalid_argument("model_every must be >= 1");
}

void VelocityController::reset() {
  integral.setZero();
  calls_ = 0;
  has_terms_ = false;
}

void VelocityController::actuated_part(Eigen::Ref<Eigen::VectorXd> x) const {
  const Eigen::Matrix<double, 6, 1> Mx = M_.topLeftCorner<6, 6>() * x;
  const Eigen::VectorXd UtMx = U_.transpose() * Mx;
  x -= reach_ * UtMx;
}

bool VelocityController::step(const Eigen::VectorXd& q, const Eigen::VectorXd& v, const Eigen::VectorXd& zeta_ref,
                              double dt, ControlStep& out) {
  const Eigen::Index nv = v.size(), n = nv - 6;
  Eigen::VectorXd e = zeta_ref - v;
  if (calls_ % model_every_ == 0 || !has_terms_) {
    model_.compute(q, v, M_, n0_);
    if (U_.cols() > 0) reach_ = M_.topLeftCorner<6, 6>().partialPivLu().solve(U_);
    has_terms_ = true;
  }
  ++calls_;
  Eigen::VectorXd trial = integral + e * dt;
  if (U_.cols() > 0) {
    actuated_part(e.head(6));
    actuated_part(trial.head(6));
  }
  const Eigen::VectorXd gain = (kp_.array() * e.array() + ki_.array() * trial.array()).matrix();
  out.tau_requested.noalias() = M_ * gain;
  out.tau_requested += n0_;
  out.tau_requested.tail(n) +=
      (friction_.array() * (zeta_ref.tail(n).array() + omega_q_ * trial.tail(n).array())).matrix();
  const Eigen::Matrix<double, 6, 1> wrench = out.tau_requested.head<6>();
  if (!allocator_.allocate(wrench, out.thrust, out.thrust_saturated)) return false;
  const Eigen::VectorXd tau_q = out.tau_requested.tail(n).cwiseMax(eff_lo_).cwiseMin(eff_hi_);
  const bool any = out.thrust_saturated.any();
  out.saturated.resize(nv);
  out.saturated.head(6).setConstant(any);
  out.saturated.tail(n) = tau_q.array() != out.tau_requested.tail(n).array();
  for (Eigen::Index i = 0; i < nv; ++i)
    if (!out.saturated[i]) integral[i] = trial[i];
  out.tau.resize(nv);
  out.tau.head<6>().noalias() = allocator_.matrix() * out.thrust;
  out.tau.tail(n) = tau_q;
  return true;
}

}  // namespace uvms_wbc
