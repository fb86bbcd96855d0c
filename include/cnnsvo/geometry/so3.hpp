#pragma once
// Rotations with the exponential map on so(3). Tangent vectors are rotation vectors
// (axis * angle, radians); perturbations are applied on the left.
// Stored as a 3x3 matrix, kept as given: trajectory files carry 6-7 significant digits, and
// evaluation must use their matrices exactly as evo and the KITTI devkit do. Long chains of
// products (odometry) call normalized() to stay on SO(3).
#include <Eigen/Core>
#include <Eigen/Geometry>

namespace cnnsvo::geometry {

using Vec2 = Eigen::Vector2d;
using Vec3 = Eigen::Vector3d;
using Vec6 = Eigen::Matrix<double, 6, 1>;
using Mat3 = Eigen::Matrix3d;
using Mat4 = Eigen::Matrix4d;
using Mat6 = Eigen::Matrix<double, 6, 6>;

// Skew-symmetric matrix: hat(a) * b == a.cross(b).
Mat3 hat(const Vec3& a);

class SO3 {
 public:
  SO3() : R_(Mat3::Identity()) {}
  explicit SO3(const Eigen::Quaterniond& q);  // normalised on construction
  // Throws std::invalid_argument unless R is orthonormal with det +1 to `tolerance`;
  // keeps R as it is.
  static SO3 fromMatrix(const Mat3& R, double tolerance = 1e-4);

  static SO3 exp(const Vec3& rotation_vector);
  Vec3 log() const;  // rotation vector with angle in [0, pi]

  SO3 operator*(const SO3& other) const { return SO3(R_ * other.R_, Raw{}); }
  Vec3 operator*(const Vec3& p) const { return R_ * p; }
  SO3 inverse() const { return SO3(R_.transpose(), Raw{}); }

  const Mat3& matrix() const { return R_; }
  Eigen::Quaterniond quaternion() const;  // unit, w >= 0
  SO3 normalized() const { return SO3(quaternion()); }  // nearest exact rotation
  // Adjoint of SO(3) is the rotation matrix itself: R exp(w) R^T = exp(R w).
  Mat3 adjoint() const { return matrix(); }
  double angle() const;  // radians, in [0, pi]

 private:
  struct Raw {};
  SO3(const Mat3& R, Raw) : R_(R) {}
  Mat3 R_;
};

}  // namespace cnnsvo::geometry
