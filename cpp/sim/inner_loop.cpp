#include "inner_loop.hpp"

#include <chrono>
#include <cmath>
#include <stdexcept>

namespace uvms_wbc {

std::vector<double> RowBlock::packed(double dt, const Eigen::VectorXd& zeta_ref) const {
  std::vector<double> out;
  for (size_t r = 0; r < steps.size(); ++r) {
    const auto i = static_cast<Eigen::Index>(r);
    out.push_back(static_cast<double>(steps[r]) * dt);      // as Python's int * float
    for (const Eigen::MatrixXd* m : {&q, &v})
      for (Eigen::Index j = 0; j < m->cols(); ++j) out.push_back((*m)(i, j));
    out.insert(out.end(), zeta_ref.data(), zeta_ref.data() + zeta_ref.size());
    for (const Eigen::MatrixXd* m : {&tau, &thrust})
      for (Eigen::Index j = 0; j < m->cols(); ++j) out.push_back((*m)(i, j));
    out.insert(out.end(), {force_true[i], force_measured[i], force_raw[i]});
  }
  return out;
}

namespace {
using Clock = std::chrono::steady_clock;
double seconds(Clock::time_point a, Clock::time_point b) { return std::chrono::duration<double>(b - a).count(); }
}  // namespace

InnerLoop::InnerLoop(Plant& plant, VelocityController& controller, double dt, int every_control, int every_record,
                     double amplitude, double frequency)
    : plant_(plant), controller_(controller), dt_(dt), amplitude_(amplitude), frequency_(frequency),
      every_control_(every_control), every_record_(every_record) {
  if (!(dt > 0.0) || every_control < 1 || every_record < 1)
    throw std::invalid_argument("dt > 0 and every_control, every_record >= 1");
}

void InnerLoop::schedule_contact_change(long step, const Eigen::Vector3d& point, double stiffness, double damping) {
  change_step_ = step;
  change_point_ = point;
  change_stiffness_ = stiffness;
  change_damping_ = damping;
}

void InnerLoop::sample(const double* noise, int count, int& used) {
  const double f = plant_.contact_force();
  double y = f;
  if (sensor.sigma > 0.0) {
    if (used >= count) throw std::invalid_argument("force sensor: fewer noise draws than samples");
    y = f + sensor.sigma * noise[used++];
  }
  sensor.truth = f;
  sensor.raw = y;
  if (sensor.filtered) {
    if (!sensor.has_state) {
      sensor.state = y;
      sensor.has_state = true;
    } else {
      sensor.state = sensor.state + sensor.alpha * (y - sensor.state);
    }
    y = sensor.state;
  }
  sensor.measured = y;
}

bool InnerLoop::begin_step(long k, const double* noise, int count, int& used) {
  bool changed = false;
  if (k == change_step_) {
    plant_.contact.point = change_point_;
    plant_.contact.stiffness = change_stiffness_;
    plant_.contact.damping = change_damping_;
    changed = true;
  }
  if (sensor.enabled && k % every_control_ == 0) sample(noise, count, used);
  return changed;
}

void InnerLoop::set_bounds(Eigen::VectorXd pose_lower, Eigen::VectorXd pose_upper, Eigen::VectorXd speed_limit) {
  const Eigen::Index nv = plant_.v().size();
  if (pose_lower.size() != nv || pose_upper.size() != nv || speed_limit.size() != nv)
    throw std::invalid_argument("bounds: pose lower, upper and speed limits (nv,)");
  pose_lo_ = std::move(pose_lower);
  pose_hi_ = std::move(pose_upper);
  speed_ = std::move(speed_limit);
}

LoopReport InnerLoop::advance(long k0, long k1, long total, const Eigen::VectorXd& zeta_ref, const double* noise,
                              int count, bool check_bounds, RowBlock& rows) {
  const int nq = static_cast<int>(plant_.q().size()), nv = static_cast<int>(plant_.v().size());
  if (zeta_ref.size() != nv) throw std::invalid_argument("zeta_ref must have nv entries");
  long n_rows = 0;
  for (long k = k0; k < k1; ++k) n_rows += (k % every_record_ == 0);
  rows.steps.clear();
  rows.q.resize(n_rows, nq);
  rows.v.resize(n_rows, nv);
  rows.tau.resize(n_rows, nv);
  rows.thrust.resize(n_rows, 0);
  rows.force_true.resize(n_rows);
  rows.force_measured.resize(n_rows);
  rows.force_raw.resize(n_rows);
  LoopReport rep{k1, 0};
  int used = 0;
  long r = 0;
  for (long k = k0; k < k1; ++k) {
    const double t = static_cast<double>(k) * dt_;
    if (k % every_control_ == 0) {
      const auto a = Clock::now();
      const bool ok = controller_.step(plant_.q(), plant_.v(), zeta_ref, every_control_ * dt_, last);
      rep.controller_s += seconds(a, Clock::now());
      if (!ok) {
        rep.status = 2;
        rep.next_step = k;
        break;
      }
    }
    if (k % every_record_ == 0) {
      if (r == 0) rows.thrust.resize(n_rows, last.thrust.size());
      rows.steps.push_back(k);
      rows.q.row(r) = plant_.q().transpose();
      rows.v.row(r) = plant_.v().transpose();
      rows.tau.row(r) = last.tau.transpose();
      rows.thrust.row(r) = last.thrust.transpose();
      rows.force_true[r] = sensor.truth;
      rows.force_measured[r] = sensor.measured;
      rows.force_raw[r] = sensor.raw;
      ++r;
    }
    const auto a = Clock::now();
    Vector6 f_d = Vector6::Zero();
    f_d[1] = amplitude_ * std::sin(frequency_ * t);
    f_d[2] = amplitude_ * std::cos(frequency_ * t);
    plant_.step(last.tau, f_d, dt_);
    if (!plant_.finite()) {
      rep.plant_s += seconds(a, Clock::now());
      rep.status = 1;
      rep.next_step = k + 1;
      break;
    }
    if (k + 1 < total) plant_.prepare();   // the next step's dynamics (its sensor sample reads their frames)
    rep.plant_s += seconds(a, Clock::now());
    if (k + 1 < total) {
      const auto b = Clock::now();
      if (begin_step(k + 1, noise, count, used)) rep.contact_change = k + 1;
      rep.sensor_s += seconds(b, Clock::now());
    }
  }
  rows.q.conservativeResize(r, nq);
  rows.v.conservativeResize(r, nv);
  rows.tau.conservativeResize(r, nv);
  rows.thrust.conservativeResize(r, rows.thrust.cols());
  rows.force_true.conservativeResize(r);
  rows.force_measured.conservativeResize(r);
  rows.force_raw.conservativeResize(r);
  if (rep.status == 0 && used != count) throw std::invalid_argument("force sensor: more noise draws than samples");
  if (rep.status == 0 && check_bounds && pose_lo_.size() > 0) {
    const Eigen::VectorXd eta = plant_.pose();
    const bool out = (eta.array() < pose_lo_.array()).any() || (eta.array() > pose_hi_.array()).any() ||
                     (plant_.v().array().abs() > speed_.array()).any();
    if (out) rep.status = 3;
  }
  return rep;
}

}  // namespace uvms_wbc
