// Thrust allocation within limits (uvms_wbc.model.thrusters.ThrusterSet.allocate): the pseudo-inverse answer
// when it respects the limits, else the optimum of the regularised bounded least squares by bounded-variable
// least squares (Stark and Parker 1995), with the initialisation and stopping rules of scipy's
// lsq_linear(method="bvls").
#pragma once

#include <Eigen/Dense>

namespace uvms_wbc {

using BoolArray = Eigen::Array<bool, Eigen::Dynamic, 1>;

struct BvlsResult {
  int status;        // 1: optimality conditions met within tol; 2: cost change below tol; 3: unconstrained
                     // optimum inside the bounds; 0: max_iter reached
  int iterations;
  double optimality;  // largest violation of the optimality conditions (max |g| on the free variables)
};

// min ||A x - b||^2 / 2 s.t. lower <= x <= upper (finite bounds, lower < upper).
BvlsResult bounded_least_squares(const Eigen::MatrixXd& A, const Eigen::VectorXd& b, const Eigen::VectorXd& lower,
                                 const Eigen::VectorXd& upper, double tol, int max_iter, Eigen::VectorXd& x);

class Allocator {
 public:
  // matrix B (6, k); inverse (k, 6): B^-1 or its pseudo-inverse; eps: the regularisation weight of ||u||^2;
  // sat_tol [N]: a command this close to a limit counts as saturated.
  Allocator(Eigen::MatrixXd matrix, Eigen::MatrixXd inverse, Eigen::VectorXd min_thrust,
            Eigen::VectorXd max_thrust, double eps, double sat_tol, double tol, int max_iter);
  int count() const { return static_cast<int>(matrix_.cols()); }
  const Eigen::MatrixXd& matrix() const { return matrix_; }
  // thrust (k,), saturated (k,); returns false when the bounded least squares did not converge.
  bool allocate(const Eigen::Matrix<double, 6, 1>& tau, Eigen::VectorXd& thrust, BoolArray& saturated) const;

 private:
  Eigen::MatrixXd matrix_, inverse_, augmented_;
  Eigen::VectorXd lo_, hi_;
  double sat_tol_, tol_;
  int max_iter_;
};

}  // namespace uvms_wbc
