#include "cnnsvo/tracking/pose_optimizer.hpp"

#include <Eigen/Cholesky>
#include <algorithm>
#include <cmath>

#include "cnnsvo/geometry/pinhole_camera.hpp"

namespace cnnsvo::tracking {

namespace {
using geometry::SE3;
using geometry::Vec2;
using geometry::Vec3;
using geometry::Vec6;

Vec2 unitPlaneError(const SE3& T_cam_world, const PoseObservation& o) {
  const Vec3 p = T_cam_world * o.point_world;
  return Vec2(p.x() / p.z(), p.y() / p.z()) - o.unit_plane;
}

double tukeyWeight(double e, double scale) {
  const double u = e / (4.6851 * scale);
  return std::abs(u) >= 1.0 ? 0.0 : (1.0 - u * u) * (1.0 - u * u);
}

// 1.4826 * median |e| over the points in front of the camera, as SVO. For 2-D errors that is
// 1.75 sigma (the norm's median is 1.18 sigma), so Tukey cuts at 8.2 sigma; 0.8493, which
// gives sigma, changed the 13 benchmark scenes both ways (Sim3 ATE mean CNN 23.1 -> 23.5 mm,
// SVO 28.7 -> 26.6 mm, 6 of 13 CNN scenes better) and is not taken. Nor is a rollback of a step
// that raises the robust cost (SVO keeps every step): CNN 23.1 -> 23.5 mm, SVO unchanged
// (docs/BENCHMARKS.md, twenty-ninth session).
double madScale(const SE3& T, const std::vector<PoseObservation>& obs) {
  std::vector<double> e;
  e.reserve(obs.size());
  for (const auto& o : obs)
    if ((T * o.point_world).z() > 0) e.push_back(unitPlaneError(T, o).norm());
  if (e.empty()) return 0.0;
  std::nth_element(e.begin(), e.begin() + long(e.size() / 2), e.end());
  return 1.4826 * e[e.size() / 2];
}
}  // namespace

PoseOptimizationResult optimizePose(const SE3& T_initial, const std::vector<PoseObservation>& obs,
                                    double focal_px, const PoseOptimizationOptions& options) {
  PoseOptimizationResult result;
  SE3 T = T_initial;
  const double min_scale = options.min_scale_px / focal_px;
  for (int iter = 0; iter < options.max_iterations; ++iter) {
    // The scale follows the errors as the pose improves, so early gross errors do not leave
    // the weights too permissive; it never drops below the measurement noise.
    const double scale = std::max(madScale(T, obs), min_scale);
    Eigen::Matrix<double, 6, 6> H = Eigen::Matrix<double, 6, 6>::Zero();
    Vec6 b = Vec6::Zero();
    for (const auto& o : obs) {
      const Vec3 p = T * o.point_world;
      if (p.z() <= 0) continue;
      const Vec2 e = unitPlaneError(T, o);
      const double w = tukeyWeight(e.norm(), scale);
      if (w == 0) continue;
      const Eigen::Matrix<double, 2, 6> J = geometry::unitPlaneJacobianWrtPose(p);
      H.noalias() += w * J.transpose() * J;
      b.noalias() -= w * J.transpose() * e;
    }
    const Vec6 delta = H.ldlt().solve(b);
    if (!delta.allFinite()) break;
    T = SE3::exp(delta) * T;  // left perturbation, as the Jacobian
    T = SE3(T.rotation().normalized(), T.translation());
    ++result.iterations;
    if (delta.norm() < options.eps) break;
  }
  result.T_cam_world = T;
  const double threshold = options.outlier_threshold_px / focal_px;
  double sum = 0;
  int inliers = 0;
  result.inlier.resize(obs.size());
  for (size_t i = 0; i < obs.size(); ++i) {
    const bool in_front = (T * obs[i].point_world).z() > 0;
    const double e = in_front ? unitPlaneError(T, obs[i]).norm() : 1e9;
    result.inlier[i] = e <= threshold;
    if (result.inlier[i]) {
      sum += e * e;
      ++inliers;
    } else {
      ++result.outliers;
    }
  }
  result.inlier_rms_px = inliers ? std::sqrt(sum / inliers) * focal_px : 0.0;
  return result;
}

}  // namespace cnnsvo::tracking
