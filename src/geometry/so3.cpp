#include "cnnsvo/geometry/so3.hpp"

#include <cmath>
#include <stdexcept>
#include <string>

namespace cnnsvo::geometry {

Mat3 hat(const Vec3& a) {
  Mat3 m;
  m << 0, -a.z(), a.y(),  //
      a.z(), 0, -a.x(),   //
      -a.y(), a.x(), 0;
  return m;
}

SO3::SO3(const Eigen::Quaterniond& q) : R_(q.normalized().toRotationMatrix()) {}

SO3 SO3::fromMatrix(const Mat3& R, double tolerance) {
  if (!R.allFinite()) throw std::invalid_argument("rotation matrix has non-finite entries");
  const double orthogonality = (R * R.transpose() - Mat3::Identity()).cwiseAbs().maxCoeff();
  const double det = R.determinant();
  if (orthogonality > tolerance || std::abs(det - 1.0) > tolerance)
    throw std::invalid_argument("a rotation matrix (|R R^T - I| = " +
                                std::to_string(orthogonality) +
                                ", det = " + std::to_string(det) + ")");
  return SO3(R, Raw{});
}

Eigen::Quaterniond SO3::quaternion() const {
  Eigen::Quaterniond q(R_);
  q.normalize();
  if (q.w() < 0) q.coeffs() *= -1.0;  // one sign per rotation
  return q;
}

SO3 SO3::exp(const Vec3& w) {
  const double theta = w.norm();
  const double half = 0.5 * theta;
  // sin(theta/2)/theta by Taylor series near zero keeps exp smooth at the identity.
  const double k = theta < 1e-8 ? 0.5 - theta * theta / 48.0 : std::sin(half) / theta;
  return SO3(Eigen::Quaterniond(std::cos(half), k * w.x(), k * w.y(), k * w.z()));
}

Vec3 SO3::log() const {
  const Eigen::Quaterniond q = quaternion();
  const Vec3 v = q.vec();
  const double s = v.norm();
  const double w = q.w();  // >= 0
  // theta = 2 atan2(s, w) is accurate for all angles; divide by s except near identity.
  if (s < 1e-10) return (2.0 / w - (2.0 / 3.0) * s * s / (w * w * w)) * v;
  return (2.0 * std::atan2(s, w) / s) * v;
}

double SO3::angle() const { return log().norm(); }

}  // namespace cnnsvo::geometry
