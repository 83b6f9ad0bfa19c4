// M(q), n(q, v) of uvms_wbc.model.robot.UVMS._dynamics on Pinocchio's C++ API (the one translation unit with
// Pinocchio's algorithm headers).
#include "dynamics.hpp"

#include <pinocchio/algorithm/crba.hpp>
#include <pinocchio/algorithm/frames.hpp>
#include <pinocchio/algorithm/jacobian.hpp>
#include <pinocchio/algorithm/joint-configuration.hpp>
#include <pinocchio/algorithm/kinematics.hpp>
#include <pinocchio/algorithm/rnea.hpp>
#include <pinocchio/multibody.hpp>
#include <stdexcept>
#include <utility>

#include "model_io.hpp"

namespace uvms_wbc {

struct Dynamics::Impl {
  // The data are built in place from their models (a Data copied or assigned copies Eigen's LLT members, whose
  // status field is left unset until a factorisation: an invalid enum load, reported under the sanitizer).
  Impl(pinocchio::Model m, pinocchio::Model w)
      : model(std::move(m)), water(std::move(w)), data(model), water_data(water) {}
  pinocchio::Model model, water;
  pinocchio::Data data, water_data;
  std::vector<HydroElement> elements;
  std::vector<int> joints;      // joints that carry elements, ascending
  std::vector<int> slot;        // element -> index in joints
  std::vector<int> width;       // joint -> columns of its Jacobian that can be non-zero (ancestors come first)
  std::vector<Matrix6x> J;      // LOCAL joint Jacobians (6, nv)
  std::vector<Vector6> a0;      // spatial accelerations at zero joint acceleration, LOCAL
  Eigen::VectorXd zero;
  Matrix6x Je, MJe;
};

Dynamics::Dynamics(const std::string& model, const std::string& water, std::vector<HydroElement> elements,
                   Eigen::VectorXd friction, bool damping, bool friction_on)
    : impl_(std::make_unique<Impl>(model_from_string(model), model_from_string(water))),
      friction_(std::move(friction)),
      damping_(damping),
      friction_on_(friction_on) {
  Impl& m = *impl_;
  if (m.water.nv != m.model.nv || m.water.njoints != m.model.njoints)
    throw std::invalid_argument("the displaced-water model does not have the rigid-body model's joints");
  if (friction_.size() != m.model.nv - 6)
    throw std::invalid_argument("joint friction must have nv - 6 entries");
  m.elements = std::move(elements);
  for (const auto& e : m.elements) {
    if (e.joint < 1 || e.joint >= m.model.njoints) throw std::invalid_argument("hydrodynamic element on no joint");
    if (std::find(m.joints.begin(), m.joints.end(), e.joint) == m.joints.end()) m.joints.push_back(e.joint);
  }
  std::sort(m.joints.begin(), m.joints.end());
  for (const auto& e : m.elements)
    m.slot.push_back(static_cast<int>(std::find(m.joints.begin(), m.joints.end(), e.joint) - m.joints.begin()));
  for (int j : m.joints) {
    m.width.push_back(m.model.joints[j].idx_v() + m.model.joints[j].nv());
    m.J.push_back(Matrix6x::Zero(6, m.model.nv));
  }
  m.a0.resize(m.joints.size());
  m.zero = Eigen::VectorXd::Zero(m.model.nv);
}

Dynamics::~Dynamics() = default;

int Dynamics::nq() const { return impl_->model.nq; }
int Dynamics::nv() const { return impl_->model.nv; }
int Dynamics::nframes() const { return static_cast<int>(impl_->model.nframes); }

void Dynamics::compute(const Eigen::VectorXd& q, const Eigen::VectorXd& v, Eigen::MatrixXd& M,
                       Eigen::VectorXd& n) {
  Impl& m = *impl_;
  const int nv = m.model.nv;
  pinocchio::forwardKinematics(m.model, m.data, q, v, m.zero);
  for (size_t i = 0; i < m.joints.size(); ++i) m.a0[i] = m.data.a[m.joints[i]].toVector();
  pinocchio::crba(m.model, m.data, q);
  M = m.data.M;
  M.triangularView<Eigen::StrictlyLower>() = M.transpose();       // crba fills the upper triangle
  n = pinocchio::nonLinearEffects(m.model, m.data, q, v);
  n -= pinocchio::computeGeneralizedGravity(m.water, m.water_data, q);   // buoyancy
  pinocchio::computeJointJacobians(m.model, m.data, q);
  for (size_t i = 0; i < m.joints.size(); ++i)
    pinocchio::getJointJacobian(m.model, m.data, m.joints[i], pinocchio::LOCAL, m.J[i]);
  for (size_t e = 0; e < m.elements.size(); ++e) {
    const HydroElement& el = m.elements[e];
    const int s = m.slot[e], w = m.width[s];
    m.Je.noalias() = el.action * m.J[s].leftCols(w);                 // element body Jacobian (6, w)
    const Vector6 nu = m.Je * v.head(w);                              // element twist
    const Vector6 acc = el.action * m.a0[s];
    const Vector6 momentum = el.added_mass * nu;
    Vector6 wrench = el.added_mass * acc;
    // nu x* (M_A nu), nu = (lin, ang): (ang x p_lin, lin x p_lin + ang x p_ang)
    const Eigen::Vector3d lin = nu.head<3>(), ang = nu.tail<3>();
    wrench.head<3>() += ang.cross(momentum.head<3>());
    wrench.tail<3>() += lin.cross(momentum.head<3>()) + ang.cross(momentum.tail<3>());
    if (damping_)
      wrench += ((el.linear_damping.array() + el.quadratic_damping.array() * nu.array().abs()) * nu.array()).matrix();
    m.MJe.noalias() = el.added_mass * m.Je;
    M.topLeftCorner(w, w).noalias() += m.Je.transpose() * m.MJe;
    n.head(w).noalias() += m.Je.transpose() * wrench;
  }
  if (friction_on_) n.tail(nv - 6) += (friction_.array() * v.tail(nv - 6).array()).matrix();
}

void Dynamics::kinematics(const Eigen::VectorXd& q) {
  pinocchio::computeJointJacobians(impl_->model, impl_->data, q);
}

void Dynamics::frame(int id, FrameState& out) {
  Impl& m = *impl_;
  const auto& oMf = pinocchio::updateFramePlacement(m.model, m.data, static_cast<pinocchio::FrameIndex>(id));
  out.position = oMf.translation();
  out.jacobian.setZero(6, m.model.nv);
  pinocchio::getFrameJacobian(m.model, m.data, static_cast<pinocchio::FrameIndex>(id),
                              pinocchio::LOCAL_WORLD_ALIGNED, out.jacobian);
}

void Dynamics::append_frame(int id, bool local, std::vector<double>& out) {
  Impl& m = *impl_;
  const auto fid = static_cast<pinocchio::FrameIndex>(id);
  const auto& oMf = pinocchio::updateFramePlacement(m.model, m.data, fid);
  for (int i = 0; i < 3; ++i)
    for (int j = 0; j < 3; ++j) out.push_back(oMf.rotation()(i, j));
  for (int i = 0; i < 3; ++i) out.push_back(oMf.translation()[i]);
  const Eigen::Quaterniond quat(oMf.rotation());      // as pinocchio.Quaternion(R) makes it
  out.insert(out.end(), {quat.w(), quat.x(), quat.y(), quat.z()});
  for (const auto frame : {pinocchio::LOCAL_WORLD_ALIGNED, pinocchio::LOCAL}) {
    if (frame == pinocchio::LOCAL && !local) break;
    m.Je.setZero(6, m.model.nv);
    pinocchio::getFrameJacobian(m.model, m.data, fid, frame, m.Je);
    for (int i = 0; i < 6; ++i)
      for (int j = 0; j < m.model.nv; ++j) out.push_back(m.Je(i, j));
  }
}

Eigen::VectorXd Dynamics::pose(const Eigen::VectorXd& q) const {
  const pinocchio::Model& model = impl_->model;
  Eigen::VectorXd ref = pinocchio::neutral(model);
  ref.head<7>() = q.head<7>();
  Eigen::VectorXd dq(model.nv);
  pinocchio::difference(model, ref, q, dq);
  const Eigen::Matrix3d R = Eigen::Quaterniond(q[6], q[3], q[4], q[5]).toRotationMatrix();
  Eigen::VectorXd eta(model.nv);
  eta.head<3>() = q.head<3>();
  eta.segment<3>(3) = pinocchio::rpy::matrixToRpy(R);
  eta.tail(model.nv - 6) = dq.tail(model.nv - 6);
  return eta;
}

Eigen::VectorXd Dynamics::integrate(const Eigen::VectorXd& q, const Eigen::VectorXd& dv) const {
  Eigen::VectorXd out(q.size());
  pinocchio::integrate(impl_->model, q, dv, out);
  return out;
}

}  // namespace uvms_wbc
