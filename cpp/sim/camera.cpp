#include "camera.hpp"

#include <cmath>

namespace uvms_wbc {

const char* camera_status_text(int status) {
  static const char* const text[CAMERA_STATUS_COUNT] = {
      "seen",
      "the camera is on the far side of the target plane",
      "a point is behind the camera or outside the field of view",
      "a point does not reproject in front of the virtual camera",
      "the image points coincide",
  };
  return status >= 0 && status < CAMERA_STATUS_COUNT ? text[status] : "";
}

CameraObserver::CameraObserver(const Eigen::Matrix3d& R_E_C, const Eigen::Vector3d& l_c_E,
                               const Eigen::Matrix<double, 6, 6>& twist, const RowMatrix& points_I,
                               const Eigen::Vector3d& normal_I, const Eigen::Vector3d& centroid_I,
                               const Eigen::Matrix3d& R_I_A, const Eigen::Vector4d& bounds, double z_min,
                               double min_rz, double min_area)
    : R_E_C_(R_E_C), R_I_A_(R_I_A), l_c_E_(l_c_E), normal_I_(normal_I), centroid_I_(centroid_I), twist_(twist),
      points_I_(points_I), bounds_(bounds), z_min_(z_min), min_rz_(min_rz), min_area_(min_area) {}

CameraView CameraObserver::observe(const Eigen::Matrix3d& R_I_E, const Eigen::Vector3d& p_I_E,
                                   const Eigen::MatrixXd& J_m_E, double a_star, double z_star, bool has_offset,
                                   const Eigen::Vector2d& offset) const {
  CameraView out;
  out.R_I_C = R_I_E * R_E_C_;
  out.p_I_C = p_I_E + R_I_E * l_c_E_;
  const Eigen::Matrix3d& R_I_C = out.R_I_C;
  const Eigen::Vector3d& p_I_C = out.p_I_C;
  // the camera's distance to the target plane along its normal [m] (NaN refused too)
  out.depth = normal_I_.dot(centroid_I_ - p_I_C);
  if (!(out.depth > 0.0)) {
    out.status = CAMERA_FAR_SIDE;
    return out;
  }
  const Eigen::Index n = points_I_.rows();
  // the points in C: P_C = R_I_C^T (P_I - p_I_C), one row per point; every point checked, so that a refusal
  // names them all
  RowMatrix P_C = (points_I_.rowwise() - p_I_C.transpose()) * R_I_C;
  out.xy.resize(n, 2);
  for (Eigen::Index i = 0; i < n; ++i) {
    const double z = P_C(i, 2);
    if (!(z > z_min_)) {
      out.behind.push_back(static_cast<long>(i));
      continue;
    }
    const double x = P_C(i, 0) / z, y = P_C(i, 1) / z;
    if (!(bounds_[0] <= x && x <= bounds_[1] && bounds_[2] <= y && y <= bounds_[3])) {
      out.outside.push_back(static_cast<long>(i));
      continue;
    }
    out.xy(i, 0) = x;
    out.xy(i, 1) = y;
  }
  if (!out.behind.empty() || !out.outside.empty()) {
    out.status = CAMERA_NOT_IN_IMAGE;
    return out;
  }
  // reprojection to the virtual camera A: r = R_A_C (x, y, 1), p_a = (r_x, r_y) / r_z
  const Eigen::Matrix3d R_A_C = R_I_A_.transpose() * R_I_C;
  Eigen::MatrixX2d pa(n, 2);
  for (Eigen::Index i = 0; i < n; ++i) {
    const Eigen::Vector3d r = R_A_C.col(0) * out.xy(i, 0) + R_A_C.col(1) * out.xy(i, 1) + R_A_C.col(2);
    if (!(r[2] > min_rz_)) {
      out.rays.push_back(static_cast<long>(i));
      continue;
    }
    pa(i, 0) = r[0] / r[2];
    pa(i, 1) = r[1] / r[2];
  }
  if (!out.rays.empty()) {
    out.status = CAMERA_RAY_BEHIND_A;
    return out;
  }
  // the moments: centroid g and a = mu_20 + mu_02 of the reprojected points
  const Eigen::RowVector2d g = pa.colwise().sum() / static_cast<double>(n);
  const double a = (pa.rowwise() - g).squaredNorm();
  if (!(a >= min_area_)) {
    out.status = CAMERA_POINTS_COINCIDE;
    out.area = a;
    return out;
  }
  const double a_n = z_star * std::sqrt(a_star / a);
  out.s << a_n * g[0], a_n * g[1], a_n;
  if (has_offset) out.s.head<2>() += offset;
  // Jacobians: J_c = J_e^c J_m^E (C's twist in C); J_sa = [-R_A_C, 0] J_c; J_image = L(xy, z) J_c
  const Eigen::MatrixXd J_c = twist_ * J_m_E;
  out.J_sa = -R_A_C * J_c.topRows<3>();
  RowMatrix L(2 * n, 6);
  for (Eigen::Index i = 0; i < n; ++i) {
    const double x = out.xy(i, 0), y = out.xy(i, 1), inv_z = 1.0 / P_C(i, 2);
    L.row(2 * i) << -inv_z, 0.0, x * inv_z, x * y, -(1.0 + x * x), y;
    L.row(2 * i + 1) << 0.0, -inv_z, y * inv_z, 1.0 + y * y, -x * y, -x;
  }
  out.J_image = L * J_c;
  return out;
}

}  // namespace uvms_wbc
