#include "cnnsvo/geometry/se3.hpp"

#include <cmath>

namespace cnnsvo::geometry {

namespace {
// Left Jacobian of SO(3), V in Sophus: t = V(omega) * upsilon.
Mat3 leftJacobian(const Vec3& w) {
  const double theta = w.norm();
  const Mat3 W = hat(w);
  if (theta < 1e-6) return Mat3::Identity() + 0.5 * W + (1.0 / 6.0) * W * W;
  const double t2 = theta * theta;
  return Mat3::Identity() + (1.0 - std::cos(theta)) / t2 * W +
         (theta - std::sin(theta)) / (t2 * theta) * W * W;
}

Mat3 leftJacobianInverse(const Vec3& w) {
  const double theta = w.norm();
  const Mat3 W = hat(w);
  if (theta < 1e-6) return Mat3::Identity() - 0.5 * W + (1.0 / 12.0) * W * W;
  const double half = 0.5 * theta;
  const double coeff = (1.0 - half * std::cos(half) / std::sin(half)) / (theta * theta);
  return Mat3::Identity() - 0.5 * W + coeff * W * W;
}
}  // namespace

SE3 SE3::fromMatrix(const Eigen::Matrix<double, 3, 4>& Rt, double tolerance) {
  if (!Rt.allFinite()) throw std::invalid_argument("pose has non-finite entries");
  return SE3(SO3::fromMatrix(Rt.leftCols<3>(), tolerance), Rt.col(3));
}

SE3 SE3::fromMatrix(const Mat4& T, double tolerance) {
  return fromMatrix(Eigen::Matrix<double, 3, 4>(T.topRows<3>()), tolerance);
}

SE3 SE3::exp(const Vec6& xi) {
  const Vec3 upsilon = xi.head<3>();
  const Vec3 omega = xi.tail<3>();
  return SE3(SO3::exp(omega), leftJacobian(omega) * upsilon);
}

Vec6 SE3::log() const {
  Vec6 xi;
  const Vec3 omega = rotation_.log();
  xi.head<3>() = leftJacobianInverse(omega) * translation_;
  xi.tail<3>() = omega;
  return xi;
}

Mat6 SE3::adjoint() const {
  const Mat3 R = rotation_.matrix();
  Mat6 ad = Mat6::Zero();
  ad.topLeftCorner<3, 3>() = R;
  ad.topRightCorner<3, 3>() = hat(translation_) * R;
  ad.bottomRightCorner<3, 3>() = R;
  return ad;
}

Mat4 SE3::matrix() const {
  Mat4 T = Mat4::Identity();
  T.topLeftCorner<3, 3>() = rotation_.matrix();
  T.topRightCorner<3, 1>() = translation_;
  return T;
}

Eigen::Matrix<double, 3, 4> SE3::matrix3x4() const { return matrix().topRows<3>(); }

SE3 interpolate(const SE3& a, const SE3& b, double s) {
  return a * SE3::exp(s * (a.inverse() * b).log());
}

}  // namespace cnnsvo::geometry
