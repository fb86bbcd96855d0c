#pragma once
// Rigid-body transforms. Names carry the frames: T_world_cam maps camera coordinates to world
// coordinates (p_world = T_world_cam * p_cam). Tangent vectors are ordered
// [translation (upsilon); rotation (omega)] as in Sophus and SVO's jacobian_xyz2uv.
#include <vector>

#include "cnnsvo/geometry/so3.hpp"

namespace cnnsvo::geometry {

class SE3 {
 public:
  SE3() : translation_(Vec3::Zero()) {}
  SE3(const SO3& rotation, const Vec3& translation)
      : rotation_(rotation), translation_(translation) {}
  // From a 3x4 [R|t] or 4x4 matrix; throws std::invalid_argument if R is not a rotation.
  static SE3 fromMatrix(const Eigen::Matrix<double, 3, 4>& Rt, double tolerance = 1e-4);
  static SE3 fromMatrix(const Mat4& T, double tolerance = 1e-4);

  static SE3 exp(const Vec6& xi);
  Vec6 log() const;

  SE3 operator*(const SE3& o) const {
    return SE3(rotation_ * o.rotation_, rotation_ * o.translation_ + translation_);
  }
  Vec3 operator*(const Vec3& p) const { return rotation_ * p + translation_; }
  SE3 inverse() const {
    const SO3 r_inv = rotation_.inverse();
    return SE3(r_inv, -(r_inv * translation_));
  }

  // Adjoint: T exp(xi) T^-1 = exp(Ad_T xi).
  Mat6 adjoint() const;
  Mat4 matrix() const;
  Eigen::Matrix<double, 3, 4> matrix3x4() const;

  const SO3& rotation() const { return rotation_; }
  const Vec3& translation() const { return translation_; }
  Vec3& translation() { return translation_; }

 private:
  SO3 rotation_;
  Vec3 translation_;
};

// Geodesic interpolation: s = 0 gives a, s = 1 gives b (a * exp(s * log(a^-1 b))).
SE3 interpolate(const SE3& a, const SE3& b, double s);

using SE3Vector = std::vector<SE3>;

}  // namespace cnnsvo::geometry
