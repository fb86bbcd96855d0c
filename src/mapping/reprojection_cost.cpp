#include "cnnsvo/mapping/reprojection_cost.hpp"

#include <cmath>
#include <optional>

namespace cnnsvo::mapping {

using geometry::Mat3;
using geometry::Vec3;

Mat3 leftJacobianSO3(const Vec3& w) {
  const double theta2 = w.squaredNorm();
  const Mat3 W = geometry::hat(w);
  double a, b;  // (1 - cos t) / t^2 and (t - sin t) / t^3
  if (theta2 < 1e-8) {
    a = 0.5 - theta2 / 24.0;
    b = 1.0 / 6.0 - theta2 / 120.0;
  } else {
    const double theta = std::sqrt(theta2);
    a = (1.0 - std::cos(theta)) / theta2;
    b = (theta - std::sin(theta)) / (theta2 * theta);
  }
  return Mat3::Identity() + a * W + b * W * W;
}

void PoseTerms::computeFor(const double* pose) {
  w = Vec3(pose[0], pose[1], pose[2]);
  double R_data[9];
  ceres::AngleAxisToRotationMatrix(pose, ceres::ColumnMajorAdapter3x3(R_data));
  R = Eigen::Map<const Eigen::Matrix<double, 3, 3, Eigen::ColMajor>>(R_data);
  J_l = leftJacobianSO3(w);
}

bool ReprojectionCost::Evaluate(double const* const* parameters, double* residuals,
                                double** jacobians) const {
  const double* pose = parameters[0];
  const double* point = parameters[1];
  // The shared terms when they are this pose's; else its own (constructed only then: this
  // runs for every residual of every iteration).
  std::optional<PoseTerms> own;
  const PoseTerms* terms = shared_ && shared_->areFor(pose) ? shared_ : nullptr;
  if (!terms) {
    own.emplace().computeFor(pose);
    terms = &*own;
  }
  const Mat3& R = terms->R;
  const Vec3 X(point[0], point[1], point[2]);
  const Vec3 RX = R * X;
  const Vec3 p = RX + Vec3(pose[3], pose[4], pose[5]);
  if (!(p.z() > 0)) return false;
  const double inv_z = 1.0 / p.z();
  residuals[0] = f_ * (p.x() * inv_z - obs_.x());
  residuals[1] = f_ * (p.y() * inv_z - obs_.y());
  if (!jacobians) return true;
  Eigen::Matrix<double, 2, 3> d_p;
  d_p << f_ * inv_z, 0.0, -f_ * p.x() * inv_z * inv_z,  //
      0.0, f_ * inv_z, -f_ * p.y() * inv_z * inv_z;
  if (jacobians[0]) {
    Eigen::Map<Eigen::Matrix<double, 2, 6, Eigen::RowMajor>> J(jacobians[0]);
    J.leftCols<3>() = d_p * (-geometry::hat(RX)) * terms->J_l;
    J.rightCols<3>() = d_p;
  }
  if (jacobians[1]) {
    Eigen::Map<Eigen::Matrix<double, 2, 3, Eigen::RowMajor>> J(jacobians[1]);
    J = d_p * R;
  }
  return true;
}

}  // namespace cnnsvo::mapping
