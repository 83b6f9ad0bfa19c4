// The UVMS dynamics on Pinocchio's C++ API: M(q) and n(q, v) with every hydrodynamic term, and the frame
// kinematics they leave behind. Pinocchio's headers stay in dynamics.cpp and model_io.cpp (pimpl): this
// header is Eigen only, so the rest of the module compiles without them.
#pragma once

#include <Eigen/Dense>
#include <memory>
#include <string>
#include <vector>

namespace uvms_wbc {

using Matrix6 = Eigen::Matrix<double, 6, 6>;
using Vector6 = Eigen::Matrix<double, 6, 1>;
using Matrix6x = Eigen::Matrix<double, 6, Eigen::Dynamic>;

// One hydrodynamic element rigidly attached to a joint (units and frames as uvms_wbc.model.hydrodynamics).
struct HydroElement {
  int joint;                  // Pinocchio joint index
  Matrix6 action;             // joint-frame twist -> element-frame twist
  Matrix6 added_mass;         // M_A about the element's origin, in its frame
  Vector6 linear_damping;     // D_l (diagonal)
  Vector6 quadratic_damping;  // D_q (diagonal)
};

// The placement (origin in I) and LOCAL_WORLD_ALIGNED Jacobian (6, nv) of one frame.
struct FrameState {
  Eigen::Vector3d position;
  Matrix6x jacobian;
};

class Dynamics {
 public:
  // model, water: Pinocchio's string serialization of the rigid-body model and of its displaced-water copy
  // (uvms_wbc.model.hydrodynamics.displaced_water_model); friction (n_joints,) viscous joint friction
  // [N m s], added to n only when `friction` is on.
  Dynamics(const std::string& model, const std::string& water, std::vector<HydroElement> elements,
           Eigen::VectorXd friction, bool damping, bool friction_on);
  ~Dynamics();
  Dynamics(const Dynamics&) = delete;
  Dynamics& operator=(const Dynamics&) = delete;

  int nq() const;
  int nv() const;
  int nframes() const;
  bool friction_on() const { return friction_on_; }
  const Eigen::VectorXd& joint_friction() const { return friction_; }

  // M (nv, nv) and n (nv,) at (q, v), as UVMS._dynamics; leaves the joint placements and Jacobians at q.
  void compute(const Eigen::VectorXd& q, const Eigen::VectorXd& v, Eigen::MatrixXd& M, Eigen::VectorXd& n);
  // Joint placements and Jacobians at q only (what frame() reads).
  void kinematics(const Eigen::VectorXd& q);
  // Frame `id` from the kinematics the last compute() or kinematics() left.
  void frame(int id, FrameState& out);
  // The same kinematics' frame `id` appended to out: its placement in I (R row-major, then p), R's unit
  // quaternion (w, x, y, z), its LOCAL_WORLD_ALIGNED Jacobian (6, nv, row-major) and, with `local`, its LOCAL one.
  void append_frame(int id, bool local, std::vector<double>& out);
  // eta = [x, y, z, roll, pitch, yaw, joint angles] (uvms_wbc.model.robot.UVMS.pose_vector): Euler ZYX of the
  // base quaternion, the joints relative to zero (continuous joints unwrapped to (-pi, pi]).
  Eigen::VectorXd pose(const Eigen::VectorXd& q) const;
  // q (+) dv on the configuration manifold.
  Eigen::VectorXd integrate(const Eigen::VectorXd& q, const Eigen::VectorXd& dv) const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
  Eigen::VectorXd friction_;
  bool damping_, friction_on_;
};

}  // namespace uvms_wbc
