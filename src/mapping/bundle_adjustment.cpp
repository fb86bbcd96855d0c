#include "cnnsvo/mapping/bundle_adjustment.hpp"

#include "cnnsvo/mapping/reprojection_cost.hpp"

#include <ceres/ceres.h>
#include <ceres/rotation.h>

#include <algorithm>
#include <array>
#include <chrono>
#include <map>
#include <set>

namespace cnnsvo::mapping {

namespace {

std::array<double, 6> poseParameters(const geometry::SE3& T) {
  const geometry::Vec3 w = T.rotation().log(), t = T.translation();
  return {w.x(), w.y(), w.z(), t.x(), t.y(), t.z()};
}

geometry::SE3 poseFrom(const std::array<double, 6>& p) {
  return geometry::SE3(geometry::SO3::exp(geometry::Vec3(p[0], p[1], p[2])),
                       geometry::Vec3(p[3], p[4], p[5]));
}

struct Residual {
  map::Frame* keyframe;
  int feature;
  map::MapPoint* point;
};

double rms(const std::vector<double>& sq) {
  if (sq.empty()) return 0;
  double s = 0;
  for (double v : sq) s += v;
  return std::sqrt(s / double(sq.size()));
}

using Poses = std::map<map::Frame*, std::array<double, 6>>;

// The keyframes whose poses stay fixed: the observers outside the core; with none (the first
// keyframes of a map) the oldest core keyframe, and from three keyframes on the second oldest
// too: one fixed pose leaves the monocular scale free, and a map that starts inconsistent (a
// depth prior's errors) then slides along it. Two keyframes alone keep the second free: that
// is the first map's two-view BA. And the keyframes that hold the gauge of a depth-prior
// recovery (Frame::holdsGauge): the part of the map that starts there is tied to the older
// map by the few points the first frames after a loss match, and free, it slid along them
// (docs/BENCHMARKS.md, eighth session).
std::set<const map::Frame*> heldKeyframes(const Poses& poses, const std::set<const map::Frame*>& core) {
  std::vector<const map::Frame*> by_age;
  std::set<const map::Frame*> held;
  for (const auto& kv : poses) {
    by_age.push_back(kv.first);
    if (!core.count(kv.first)) held.insert(kv.first);
  }
  std::sort(by_age.begin(), by_age.end(), [](const map::Frame* a, const map::Frame* b) { return a->id() < b->id(); });
  if (held.empty()) {
    held.insert(by_age[0]);
    if (by_age.size() >= 3) held.insert(by_age[1]);
  }
  for (const map::Frame* kf : by_age)
    if (kf->holdsGauge()) held.insert(kf);
  return held;
}

}  // namespace

BundleAdjustmentResult localBundleAdjustment(const std::vector<std::shared_ptr<map::Frame>>& core,
                                             const map::Map& map,
                                             const BundleAdjustmentOptions& options) {
  BundleAdjustmentResult result;
  const auto t0 = std::chrono::steady_clock::now();
  std::set<const map::Frame*> core_set;
  for (const auto& kf : core) core_set.insert(kf.get());

  // Points of the core keyframes, each once, in a fixed order (their ids).
  std::map<int, std::shared_ptr<map::MapPoint>> points;
  for (const auto& kf : core)
    for (const map::Feature& f : kf->features())
      if (f.observesMapPoint()) points.emplace(f.point->id, f.point);

  // Copies of the parameters: the map is read here and written once at the end.
  Poses poses;
  std::map<map::MapPoint*, std::array<double, 3>> xyz;
  std::vector<Residual> residuals;
  for (const auto& [id, point] : points) {
    int in_problem = 0;
    for (const map::Observation& o : point->observations) {
      if (!core_set.count(o.keyframe) && !map.contains(o.keyframe)) continue;
      poses.emplace(o.keyframe, poseParameters(o.keyframe->T_cam_world()));
      residuals.push_back({o.keyframe, o.feature, point.get()});
      ++in_problem;
    }
    if (in_problem == 0) continue;
    const geometry::Vec3& p = point->position_world;
    xyz.emplace(point.get(), std::array<double, 3>{p.x(), p.y(), p.z()});
  }
  if (residuals.empty()) return result;

  // One Huber loss for every residual (the problem does not own it).
  ceres::HuberLoss huber(options.huber_px);
  ceres::Problem::Options problem_options;
  problem_options.loss_function_ownership = ceres::DO_NOT_TAKE_OWNERSHIP;
  ceres::Problem problem(problem_options);
  std::map<map::MapPoint*, int> observations_in_problem;
  for (const Residual& r : residuals) {
    const map::Feature& f = r.keyframe->features()[size_t(r.feature)];
    const geometry::Vec2 uv = f.bearing.head<2>() / f.bearing.z();
    const double fx = r.keyframe->camera().fx();
    ceres::CostFunction* cost =
        options.automatic_differentiation
            ? static_cast<ceres::CostFunction*>(new ceres::AutoDiffCostFunction<ReprojectionError, 2, 6, 3>(
                  new ReprojectionError(uv, fx)))
            : new ReprojectionCost(uv, fx);
    problem.AddResidualBlock(cost, &huber, poses[r.keyframe].data(), xyz[r.point].data());
    ++observations_in_problem[r.point];
  }
  const std::set<const map::Frame*> held = heldKeyframes(poses, core_set);
  for (auto& [kf, p] : poses)
    if (held.count(kf)) {
      problem.SetParameterBlockConstant(p.data());
      ++result.fixed_keyframes;
    } else {
      ++result.optimized_keyframes;
    }
  for (auto& [point, p] : xyz) {
    ++result.points;
    if (observations_in_problem[point] < 2) {  // depth along the ray is unconstrained
      problem.SetParameterBlockConstant(p.data());
      ++result.fixed_points;
    }
  }
  result.residuals = int(residuals.size());

  const auto squaredErrors = [&]() {
    std::vector<double> sq;
    sq.reserve(residuals.size());
    for (const Residual& r : residuals) {
      const map::Feature& f = r.keyframe->features()[size_t(r.feature)];
      const ReprojectionError e(f.bearing.head<2>() / f.bearing.z(), r.keyframe->camera().fx());
      double res[2];
      e(poses[r.keyframe].data(), xyz[r.point].data(), res);
      sq.push_back(res[0] * res[0] + res[1] * res[1]);
    }
    return sq;
  };
  result.initial_rms_px = rms(squaredErrors());

  ceres::Solver::Options so;
  so.linear_solver_type = ceres::DENSE_SCHUR;
  so.max_num_iterations = options.max_iterations;
  so.num_threads = options.threads;
  so.logging_type = ceres::SILENT;
  ceres::Solver::Summary summary;
  ceres::Solve(so, &problem, &summary);
  result.iterations = int(summary.iterations.size());
  result.preprocessor_ms = 1e3 * summary.preprocessor_time_in_seconds;
  result.jacobian_ms = 1e3 * summary.jacobian_evaluation_time_in_seconds;
  result.residual_ms = 1e3 * summary.residual_evaluation_time_in_seconds;
  result.linear_solver_ms = 1e3 * summary.linear_solver_time_in_seconds;

  const std::vector<double> sq = squaredErrors();
  result.final_rms_px = rms(sq);
  // Write back, then drop the observations that are still outliers.
  for (auto& [kf, p] : poses)
    if (!held.count(kf)) kf->setPose(poseFrom(p));
  for (auto& [point, p] : xyz) point->position_world = geometry::Vec3(p[0], p[1], p[2]);
  const double limit2 = options.outlier_px * options.outlier_px;
  for (size_t i = 0; i < residuals.size(); ++i) {
    if (sq[i] <= limit2) continue;
    const Residual& r = residuals[i];
    r.keyframe->features()[size_t(r.feature)].point.reset();
    r.point->removeObservation(r.keyframe);
    if (r.point->observations.empty()) r.point->type = map::PointType::Deleted;
    ++result.outliers_removed;
  }
  result.solve_ms =
      std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();
  return result;
}

BundleAdjustmentResult twoViewBundleAdjustment(const std::shared_ptr<map::Frame>& first,
                                               const std::shared_ptr<map::Frame>& second,
                                               const map::Map& map,
                                               const BundleAdjustmentOptions& options) {
  (void)first;  // fixed: it enters the problem as an observing keyframe outside the core
  return localBundleAdjustment({second}, map, options);
}

std::vector<std::shared_ptr<map::Frame>> coreKeyframes(const std::shared_ptr<map::Frame>& keyframe,
                                                       const map::Map& map, int n) {
  std::vector<std::shared_ptr<map::Frame>> core{keyframe};
  for (const auto& kf : map.overlappingKeyframes(*keyframe, std::max(0, n - 1))) core.push_back(kf);
  return core;
}

}  // namespace cnnsvo::mapping
