// The velocity controller of uvms_wbc.control.velocity_controller (the law in its module doc) on the
// controller's own model: tau = M^ (K_p e + K_i int e) + n^_0 + F^ (qdot* + omega_q int e_q), with the model
// terms held for model_every steps, the unactuated projection for a thrust map of rank < 6, the thrust
// allocation, the joint effort clip and the anti-windup.
#pragma once

#include <Eigen/Dense>

#include "allocation.hpp"
#include "dynamics.hpp"

namespace uvms_wbc {

struct ControlStep {
  Eigen::VectorXd tau;            // (nv,) applied: [B u, clipped tau_q]
  Eigen::VectorXd tau_requested;  // (nv,) before saturation
  Eigen::VectorXd thrust;         // (k,) [N]
  BoolArray thrust_saturated;     // (k,)
  BoolArray saturated;            // (nv,)
};

class VelocityController {
 public:
  // model: the controller's model with joint friction off (its friction vector is F^); unactuated (6, 6 - r):
  // the left null space of B (no columns for a fully actuated vehicle).
  VelocityController(Dynamics& model, const Allocator& allocator, Eigen::VectorXd kp, Eigen::VectorXd ki,
                     double omega_joints, Eigen::VectorXd friction, Eigen::MatrixXd unactuated,
                     Eigen::VectorXd effort_lower, Eigen::VectorXd effort_upper, int model_every);
  // One control period dt [s]; false when the allocation did not converge (out is then incomplete).
  bool step(const Eigen::VectorXd& q, const Eigen::VectorXd& v, const Eigen::VectorXd& zeta_ref, double dt,
            ControlStep& out);
  void reset();
  const Dynamics& model() const { return model_; }
  Eigen::VectorXd integral;

 private:
  void actuated_part(Eigen::Ref<Eigen::VectorXd> x) const;
  Dynamics& model_;
  const Allocator& allocator_;
  Eigen::VectorXd kp_, ki_, friction_, eff_lo_, eff_hi_;
  double omega_q_;
  Eigen::MatrixXd U_, reach_, M_;
  Eigen::VectorXd n0_;
  int model_every_, calls_ = 0;
  bool has_terms_ = false;
};

}  // namespace uvms_wbc
