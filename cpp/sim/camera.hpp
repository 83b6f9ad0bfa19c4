// The paper's camera observation in one call (uvms_wbc.scene.Scene.extend): the camera pose from E's, the
// target points in C, their normalized image, the reprojection to the virtual camera A, the normalized image
// moments s = (x_n, y_n, a_n) (paper (11)-(13)), their Jacobian J_sa = L_a J_c^a J_e^c J_m^E (paper (14)) and the
// image-point Jacobian (2N, nv). A state it cannot see through (camera behind the target plane, a point behind
// the camera or outside the image, a ray behind A, coinciding points) returns a status instead, with what the
// refusal names (the points, the distance, the area); the bindings word it (camera_status_text here, the
// message there) and uvms_wbc.scene raises it. The Python functions of uvms_wbc.vision compute the same
// (tests/_python_observation.py composes them as the oracle); this is the simulator's one path.
#pragma once

#include <Eigen/Dense>

#include <vector>

namespace uvms_wbc {

using RowMatrix = Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>;

/// What observe returns: seen, or why not.
enum CameraStatus : int {
  CAMERA_SEEN = 0,
  CAMERA_FAR_SIDE = 1,         // the camera on the far side of the target plane (or on it)
  CAMERA_NOT_IN_IMAGE = 2,     // a point behind the camera (z_C <= z_min) or outside the image
  CAMERA_RAY_BEHIND_A = 3,     // a point's ray in A with r_z <= min_rz
  CAMERA_POINTS_COINCIDE = 4,  // a = mu_20 + mu_02 < min_area
};
constexpr int CAMERA_STATUS_COUNT = 5;

/// The one table of what a status means ("seen" for 0; "" for a code out of range).
const char* camera_status_text(int status);

struct CameraView {
  int status = CAMERA_SEEN;
  // what a refusal names (the rest of the view is then unset): the camera's distance to the target plane along
  // its normal [m] (CAMERA_FAR_SIDE: <= 0); the points behind the camera and those in front but outside the
  // image (CAMERA_NOT_IN_IMAGE); the points whose ray misses A's image plane (CAMERA_RAY_BEHIND_A); the area a
  // of the reprojected points [-] (CAMERA_POINTS_COINCIDE). Point indices are rows of points_I.
  double depth = 0.0, area = 0.0;
  std::vector<long> behind, outside, rays;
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
  double z_min() const { return z_min_; }  // [m], the depth a refusal names

 private:
  Eigen::Matrix3d R_E_C_, R_I_A_;
  Eigen::Vector3d l_c_E_, normal_I_, centroid_I_;
  Eigen::Matrix<double, 6, 6> twist_;
  RowMatrix points_I_;
  Eigen::Vector4d bounds_;
  double z_min_, min_rz_, min_area_;
};

}  // namespace uvms_wbc
