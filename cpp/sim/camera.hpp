// The paper's camera observation in one call (uvms_wbc.scene.Scene.extend): the camera pose from E's, the
// target points in C, their normalized image, the reprojection to the virtual camera A, the normalized image
// moments s = (x_n, y_n, a_n) (paper (11)-(13)), their Jacobian J_sa = L_a J_c^a J_e^c J_m^E (paper (14)) and the
// image-point Jacobian (2N, nv). A state the Python code would refuse (camera behind the target plane, a point
// behind the camera or outside the image, a ray behind A, coinciding points) returns a status instead: the
// caller then runs the Python code, which names the problem.
#pragma once

#include <Eigen/Dense>

namespace uvms_wbc {

using RowMatrix = Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>;

struct CameraView {
  int status = 0;          // 0 seen; 1 the camera on the far side of the target plane; 2 a point behind the
                           // camera or outside the image; 3 a ray behind A; 4 the points coincide
  Eigen::Matrix3d R_I_C;
  Eigen::Vector3d p_I_C;
  Eigen::Vector3d s;       // (x_n, y_n, a_n) [m], the offset added
  RowMatrix xy;            // (N, 2) normalized image points in C
  RowMatrix J_sa;          // (3, nv)
  RowMatrix J_image;       // (2N, nv)
};

class CameraObserver {
 public:
  // R_E_C, l_c_E: the camera on E; twist: (6, 6) J_e^c, E's twist in E -> C's in C; points_I (N, 3), normal_I,
  // centroid_I, R_I_A: the target; bounds: (x_lo, x_hi, y_lo, y_hi) of the normalized image; z_min [m]: nearest
  // depth seen; min_rz: the smallest ray component along A's axis; min_area: the smallest a.
  CameraObserver(const Eigen::Matrix3d& R_E_C, const Eigen::Vector3d& l_c_E, const Eigen::Matrix<double, 6, 6>& twist,
                 const RowMatrix& points_I, const Eigen::Vector3d& normal_I, const Eigen::Vector3d& centroid_I,
                 const Eigen::Matrix3d& R_I_A, const Eigen::Vector4d& bounds, double z_min, double min_rz,
                 double min_area);
  // E at (R_I_E, p_I_E) with its LOCAL Jacobian J_m_E (6, nv); a_star, z_star > 0 (checked by the caller);
  // offset added to (x_n, y_n) when has_offset.
  CameraView observe(const Eigen::Matrix3d& R_I_E, const Eigen::Vector3d& p_I_E, const Eigen::MatrixXd& J_m_E,
                     double a_star, double z_star, bool has_offset, const Eigen::Vector2d& offset) const;

 private:
  Eigen::Matrix3d R_E_C_, R_I_A_;
  Eigen::Vector3d l_c_E_, normal_I_, centroid_I_;
  Eigen::Matrix<double, 6, 6> twist_;
  RowMatrix points_I_;
  Eigen::Vector4d bounds_;
  double z_min_, min_rz_, min_area_;
};

}  // namespace uvms_wbc
