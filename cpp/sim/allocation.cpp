#include "allocation.hpp"

#include <cmath>
#include <stdexcept>
#include <vector>

namespace uvms_wbc {

namespace {

// Least squares on the columns `cols` of A (full column rank here: the regularisation rows).
Eigen::VectorXd least_squares(const Eigen::MatrixXd& A, const std::vector<int>& cols, const Eigen::VectorXd& rhs) {
  if (cols.empty()) return Eigen::VectorXd();
  Eigen::MatrixXd Af(A.rows(), static_cast<Eigen::Index>(cols.size()));
  for (size_t j = 0; j < cols.size(); ++j) Af.col(static_cast<Eigen::Index>(j)) = A.col(cols[j]);
  return Af.colPivHouseholderQr().solve(rhs);
}

// max over the variables of the optimality violation: g_i * side_i on a bound (side -1 lower, +1 upper),
// |g_i| when free.
double kkt_violation(const Eigen::VectorXd& g, const Eigen::VectorXi& side) {
  double worst = -INFINITY;
  for (Eigen::Index i = 0; i < g.size(); ++i)
    worst = std::max(worst, side[i] == 0 ? std::abs(g[i]) : g[i] * side[i]);
  return worst;
}

}  // namespace

BvlsResult bounded_least_squares(const Eigen::MatrixXd& A, const Eigen::VectorXd& b, const Eigen::VectorXd& lower,
                                 const Eigen::VectorXd& upper, double tol, int max_iter, Eigen::VectorXd& x) {
  const Eigen::Index n = A.cols();
  x = A.colPivHouseholderQr().solve(b);    // the unconstrained optimum
  if ((x.array() >= lower.array()).all() && (x.array() <= upper.array()).all()) {
    Eigen::VectorXd g = A.transpose() * (A * x - b);
    return {3, 0, g.cwiseAbs().maxCoeff()};
  }
  Eigen::VectorXi side = Eigen::VectorXi::Zero(n);
  for (Eigen::Index i = 0; i < n; ++i) {
    if (x[i] <= lower[i]) { x[i] = lower[i]; side[i] = -1; }
    else if (x[i] >= upper[i]) { x[i] = upper[i]; side[i] = 1; }
  }
  auto free_cols = [&]() {
    std::vector<int> f;
    for (Eigen::Index i = 0; i < n; ++i) if (side[i] == 0) f.push_back(static_cast<int>(i));
    return f;
  };
  auto held_rhs = [&]() {      // b - A x_held
    Eigen::VectorXd r = b;
    for (Eigen::Index i = 0; i < n; ++i) if (side[i] != 0) r -= A.col(i) * x[i];
    return r;
  };
  // Initialisation: least squares on the free variables; those it puts beyond a bound are held there,
  // until the free optimum is feasible.
  int iteration = 0;
  std::vector<int> f = free_cols();
  while (!f.empty()) {
    ++iteration;
    const Eigen::VectorXd z = least_squares(A, f, held_rhs());
    bool violated = false;
    std::vector<int> kept;
    for (size_t j = 0; j < f.size(); ++j) {
      const int i = f[j];
      if (z[j] < lower[i]) { x[i] = lower[i]; side[i] = -1; violated = true; }
      else if (z[j] > upper[i]) { x[i] = upper[i]; side[i] = 1; violated = true; }
      else kept.push_back(static_cast<int>(j));
    }
    for (int j : kept) x[f[j]] = z[j];
    if (!violated) break;
    f = free_cols();
  }
  Eigen::VectorXd r = A * x - b;
  double cost = 0.5 * r.squaredNorm();
  Eigen::VectorXd g = A.transpose() * r;
  double optimality = kkt_violation(g, side);
  const int last = max_iter + iteration;
  int status = 0;
  for (; iteration < last; ++iteration) {
    if (optimality < tol) status = 1;
    if (status != 0) break;
    // release the held variable whose gradient points most into the feasible side
    Eigen::Index release = 0;
    (g.array() * side.cast<double>().array()).maxCoeff(&release);
    side[release] = 0;
    while (true) {
      f = free_cols();
      const Eigen::VectorXd z = least_squares(A, f, held_rhs());
      double alpha = INFINITY;
      int hit = -1, hit_side = 0;
      for (size_t j = 0; j < f.size(); ++j) {
        const int i = f[j];
        double a = INFINITY;
        int s = 0;
        if (z[j] < lower[i]) { a = (lower[i] - x[i]) / (z[j] - x[i]); s = -1; }
        else if (z[j] > upper[i]) { a = (upper[i] - x[i]) / (z[j] - x[i]); s = 1; }
        if (s != 0 && a < alpha) { alpha = a; hit = static_cast<int>(j); hit_side = s; }
      }
      if (hit < 0) {
        for (size_t j = 0; j < f.size(); ++j) x[f[j]] = z[j];
        break;
      }
      for (size_t j = 0; j < f.size(); ++j) x[f[j]] = x[f[j]] * (1.0 - alpha) + alpha * z[j];
      side[f[hit]] = hit_side;
    }
    r = A * x - b;
    const double cost_new = 0.5 * r.squaredNorm();
    if (cost - cost_new < tol * cost) status = 2;
    cost = cost_new;
    g = A.transpose() * r;
    optimality = kkt_violation(g, side);
  }
  return {status, iteration, optimality};
}

Allocator::Allocator(Eigen::MatrixXd matrix, Eigen::MatrixXd inverse, Eigen::VectorXd min_thrust,
                     Eigen::VectorXd max_thrust, double eps, double sat_tol, double tol, int max_iter)
    : matrix_(std::move(matrix)), inverse_(std::move(inverse)), lo_(std::move(min_thrust)),
      hi_(std::move(max_thrust)), sat_tol_(sat_tol), tol_(tol), max_iter_(max_iter) {
  const Eigen::Index k = matrix_.cols();
  if (matrix_.rows() != 6 || inverse_.rows() != k || inverse_.cols() != 6 || lo_.size() != k || hi_.size() != k)
    throw std::invalid_argument("thrust map (6, k), its inverse (k, 6) and limits (k,) do not fit");
  augmented_.resize(6 + k, k);
  augmented_ << matrix_, std::sqrt(eps) * Eigen::MatrixXd::Identity(k, k);
}

bool Allocator::allocate(const Eigen::Matrix<double, 6, 1>& tau, Eigen::VectorXd& thrust, BoolArray& saturated) const {
  const Eigen::Index k = matrix_.cols();
  thrust.noalias() = inverse_ * tau;
  if ((thrust.array() <= hi_.array()).all() && (thrust.array() >= lo_.array()).all()) {
    saturated.setConstant(k, false);
    return true;
  }
  Eigen::VectorXd b = Eigen::VectorXd::Zero(6 + k);
  b.head<6>() = tau;
  const BvlsResult res = bounded_least_squares(augmented_, b, lo_, hi_, tol_, max_iter_, thrust);
  thrust = thrust.cwiseMax(lo_).cwiseMin(hi_);
  saturated = (thrust.array() >= hi_.array() - sat_tol_) || (thrust.array() <= lo_.array() + sat_tol_);
  return res.status >= 1;
}

}  // namespace uvms_wbc
