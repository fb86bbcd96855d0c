#include "cnnsvo/tracking/structure_optimizer.hpp"

#include <Eigen/Cholesky>
#include <algorithm>
#include <cmath>
#include <limits>
#include <set>

namespace cnnsvo::tracking {

namespace {
// Sum of squared unit-plane errors of `p` over the observations; infinite when `p` is behind
// one of the cameras, where a projection through the negative depth can land on the
// observation too (the mirror image of two diverging rays has no error at all).
double squaredError(const map::MapPoint& point, const geometry::Vec3& p) {
  double chi2 = 0;
  for (const map::Observation& o : point.observations) {
    const map::Feature& f = o.keyframe->features()[size_t(o.feature)];
    const geometry::Vec3 c = o.keyframe->T_cam_world() * p;
    if (c.z() <= 0) return std::numeric_limits<double>::infinity();
    const geometry::Vec2 e = f.bearing.head<2>() / f.bearing.z() - c.head<2>() / c.z();
    chi2 += e.squaredNorm();
  }
  return chi2;
}
}  // namespace

int optimizePoint(map::MapPoint& point, int max_iterations, double eps) {
  if (point.observations.size() < 2) return 0;
  int kept = 0;
  double chi2 = squaredError(point, point.position_world);
  // Behind a camera that observes it: the errors mean nothing there, so nothing to descend.
  if (!std::isfinite(chi2)) return 0;
  for (int it = 0; it < max_iterations; ++it) {
    Eigen::Matrix3d A = Eigen::Matrix3d::Zero();
    geometry::Vec3 b = geometry::Vec3::Zero();
    for (const map::Observation& o : point.observations) {
      const map::Feature& f = o.keyframe->features()[size_t(o.feature)];
      const geometry::Mat3 R = o.keyframe->T_cam_world().rotation().matrix();
      const geometry::Vec3 c = o.keyframe->T_cam_world() * point.position_world;
      const double z_inv = 1.0 / c.z();
      Eigen::Matrix<double, 2, 3> J;  // d(projection)/d(point in camera), times R
      J << z_inv, 0.0, -c.x() * z_inv * z_inv, 0.0, z_inv, -c.y() * z_inv * z_inv;
      const Eigen::Matrix<double, 2, 3> Jw = J * R;
      const geometry::Vec2 e = f.bearing.head<2>() / f.bearing.z() - c.head<2>() * z_inv;
      A += Jw.transpose() * Jw;
      b += Jw.transpose() * e;
    }
    const geometry::Vec3 step = A.ldlt().solve(b);
    if (!step.allFinite()) break;
    const geometry::Vec3 candidate = point.position_world + step;
    const double new_chi2 = squaredError(point, candidate);
    if (!(new_chi2 <= chi2)) break;  // rolled back (also on NaN, or behind a camera)
    point.position_world = candidate;
    chi2 = new_chi2;
    ++kept;
    if (step.norm() <= eps) break;
  }
  return kept;
}

int optimizeStructure(const map::Frame& frame, const StructureOptimizationOptions& options) {
  std::vector<map::MapPoint*> points;
  std::set<const map::MapPoint*> seen;
  for (const map::Feature& f : frame.features())
    if (f.point && f.point->type != map::PointType::Deleted && seen.insert(f.point.get()).second)
      points.push_back(f.point.get());
  const size_t n = std::min(points.size(), size_t(std::max(options.max_points, 0)));
  std::partial_sort(points.begin(), points.begin() + long(n), points.end(),
                    [](const map::MapPoint* a, const map::MapPoint* b) {
                      return a->last_structure_optim_frame < b->last_structure_optim_frame;
                    });
  for (size_t i = 0; i < n; ++i) {
    optimizePoint(*points[i], options.max_iterations, options.eps);
    points[i]->last_structure_optim_frame = frame.id();
  }
  return int(n);
}

}  // namespace cnnsvo::tracking
