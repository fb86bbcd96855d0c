#include "cnnsvo/mapping/bundle_adjustment.hpp"

#include "cnnsvo/mapping/reprojection_cost.hpp"
#include "cnnsvo/tracking/reprojector.hpp"

#include <ceres/ceres.h>
#include <ceres/rotation.h>

#include <algorithm>
#include <array>
#include <chrono>
#include <cmath>
#include <limits>
#include <map>
#include <optional>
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

// Over the finite squared errors (a point behind its camera has none).
double rms(const std::vector<double>& sq) {
  double s = 0;
  int n = 0;
  for (double v : sq)
    if (std::isfinite(v)) s += v, ++n;
  return n ? std::sqrt(s / n) : 0.0;
}

struct PoseBlock {
  std::shared_ptr<map::Frame> keyframe;  // kept alive while the tracker may drop it from the map
  std::array<double, 6> parameters;
  PoseTerms terms;  // R and J_l at `parameters`, shared by the pose's residuals
};
using Poses = std::vector<PoseBlock>;

// Brings every pose's terms to the point Ceres is about to evaluate: a few poses, where the
// residuals would compute them thousands of times (a fifth of the evaluation time,
// docs/BENCHMARKS.md, sixteenth session).
class PoseTermsUpdate final : public ceres::EvaluationCallback {
 public:
  explicit PoseTermsUpdate(Poses& poses) : poses_(poses) {}
  void PrepareForEvaluation(bool /*evaluate_jacobians*/, bool /*new_evaluation_point*/) override {
    for (PoseBlock& pose : poses_)
      if (!pose.terms.areFor(pose.parameters.data())) pose.terms.computeFor(pose.parameters.data());
  }

 private:
  Poses& poses_;
};

// The keyframe an observation names, as the map or the core holds it.
std::shared_ptr<map::Frame> sharedKeyframe(const map::Frame* keyframe,
                                           const std::vector<std::shared_ptr<map::Frame>>& core,
                                           const map::Map& map) {
  for (const auto& kf : core)
    if (kf.get() == keyframe) return kf;
  for (const auto& kf : map.keyframes())
    if (kf.get() == keyframe) return kf;
  return nullptr;
}

// The keyframes whose poses stay fixed: the observers outside the core, and from three
// keyframes on at least two, the oldest filling up: one fixed pose leaves the monocular scale
// free (the core and its points scale about that camera's centre and reproject as before), and
// a map that starts inconsistent (a depth prior's errors) then slides along it. SVO holds only
// the outside observers, one where there is one. Two keyframes alone keep the second free: that
// is the first map's two-view BA. And the keyframes that hold the gauge of a depth-prior
// recovery (Frame::holdsGauge): the part of the map that starts there is tied to the older
// map by the few points the first frames after a loss match, and free, it slid along them
// (docs/BENCHMARKS.md, eighth session).
std::set<const map::Frame*> heldKeyframes(const Poses& poses, const std::set<const map::Frame*>& core) {
  std::vector<const map::Frame*> by_age;
  std::set<const map::Frame*> held;
  for (const PoseBlock& pose : poses) {
    by_age.push_back(pose.keyframe.get());
    if (!core.count(pose.keyframe.get())) held.insert(pose.keyframe.get());
  }
  std::sort(by_age.begin(), by_age.end(), [](const map::Frame* a, const map::Frame* b) { return a->id() < b->id(); });
  if (held.empty()) held.insert(by_age[0]);
  for (const map::Frame* kf : by_age) {
    if (held.size() >= 2 || by_age.size() < 3) break;
    held.insert(kf);
  }
  for (const map::Frame* kf : by_age)
    if (kf->holdsGauge()) held.insert(kf);
  return held;
}

using Clock = std::chrono::steady_clock;
double msSince(Clock::time_point start) {
  return std::chrono::duration<double, std::milli>(Clock::now() - start).count();
}

}  // namespace

// The problem, with copies of everything it reads of the map.
struct LocalBundleAdjustment::State {
  BundleAdjustmentOptions options;
  BundleAdjustmentResult result;
  // One observation in the problem: keyframe `pose` (an index into the poses) sees point
  // `point` (an index into the points) as its feature `feature`, at `unit_plane`. Indices, not
  // pointers into maps, so that building a thousand-point problem costs little next to solving
  // it; the observation is copied, so the solve reads nothing of the map.
  struct Residual {
    size_t pose;
    int feature;
    size_t point;
    geometry::Vec2 unit_plane;
    double fx;
  };
  // An observation of a point behind its keyframe's camera: an outlier, with no residual.
  struct Behind {
    std::shared_ptr<map::MapPoint> point;
    std::shared_ptr<map::Frame> keyframe;
    int feature;
  };
  Poses poses;
  std::vector<std::shared_ptr<map::MapPoint>> points;
  std::vector<std::array<double, 3>> xyz;
  std::vector<geometry::Vec3> read_positions;  // the points' positions when the problem was read
  std::vector<int> observations_in_problem;
  std::vector<Residual> residuals;
  std::vector<Behind> behind;
  std::set<const map::Frame*> held;
  std::vector<double> final_squared_errors;
  // Declared before the problem, which owns none of them and is destroyed first.
  std::unique_ptr<ceres::HuberLoss> huber;
  std::vector<std::unique_ptr<ceres::CostFunction>> costs;
  std::unique_ptr<PoseTermsUpdate> pose_terms_update;
  std::unique_ptr<ceres::Problem> problem;

  // The pose of a keyframe already in the problem (a handful: a linear search).
  std::optional<size_t> findPose(const map::Frame* keyframe) const {
    for (size_t k = 0; k < poses.size(); ++k)
      if (poses[k].keyframe.get() == keyframe) return k;
    return std::nullopt;
  }
  size_t addPose(std::shared_ptr<map::Frame> keyframe) {
    const std::array<double, 6> parameters = poseParameters(keyframe->T_cam_world());
    poses.push_back({std::move(keyframe), parameters, {}});
    return poses.size() - 1;
  }

  std::vector<double> squaredErrors() const {
    std::vector<double> sq;
    sq.reserve(residuals.size());
    for (const Residual& r : residuals) {
      const ReprojectionError e(r.unit_plane, r.fx);
      double res[2];
      sq.push_back(e(poses[r.pose].parameters.data(), xyz[r.point].data(), res)
                       ? res[0] * res[0] + res[1] * res[1]
                       : std::numeric_limits<double>::infinity());
    }
    return sq;
  }

  void read(const std::vector<std::shared_ptr<map::Frame>>& core, const map::Map& map);
  void buildProblem();
};

void LocalBundleAdjustment::State::read(const std::vector<std::shared_ptr<map::Frame>>& core,
                                        const map::Map& map) {
  std::set<const map::Frame*> core_set;
  for (const auto& kf : core) core_set.insert(kf.get());
  // Points of the core keyframes, each once, in a fixed order (their ids).
  std::map<int, std::shared_ptr<map::MapPoint>> core_points;
  for (const auto& kf : core)
    for (const map::Feature& f : kf->features())
      if (f.observesMapPoint()) core_points.emplace(f.point->id, f.point);
  points.reserve(core_points.size());
  xyz.reserve(core_points.size());
  for (const auto& [id, point] : core_points) {
    const size_t i = points.size();
    int in_problem = 0;
    for (const map::Observation& o : point->observations) {
      // A keyframe met before is in the problem; a new one must be in the core or the map, and
      // its shared pointer is looked up once (its pose joins with its first residual).
      const std::optional<size_t> known = findPose(o.keyframe);
      if (!known && !core_set.count(o.keyframe) && !map.contains(o.keyframe)) continue;
      const auto shared = [&] { return known ? poses[*known].keyframe : sharedKeyframe(o.keyframe, core, map); };
      // Behind the camera (a step of an earlier BA, a wrong match): no residual to start from,
      // and an outlier to remove.
      if (!((o.keyframe->T_cam_world() * point->position_world).z() > 0)) {
        behind.push_back({point, shared(), o.feature});
        continue;
      }
      const size_t pose = known ? *known : addPose(shared());
      const map::Frame& kf = *poses[pose].keyframe;
      const map::Feature& f = kf.features()[size_t(o.feature)];
      // Unit weights at every pyramid level (SVO's information is 1 / 2^level): the matcher
      // aligns each feature on the finest level it can, as for the pose optimisation.
      residuals.push_back({pose, o.feature, i, f.bearing.head<2>() / f.bearing.z(), kf.camera().fx()});
      ++in_problem;
    }
    if (in_problem == 0) continue;
    const geometry::Vec3& p = point->position_world;
    points.push_back(point);
    xyz.push_back({p.x(), p.y(), p.z()});
    read_positions.push_back(p);
    observations_in_problem.push_back(in_problem);
  }
  if (!residuals.empty()) held = heldKeyframes(poses, core_set);
}

void LocalBundleAdjustment::State::buildProblem() {
  // One Huber loss for every residual.
  huber = std::make_unique<ceres::HuberLoss>(options.huber_px);
  costs.reserve(residuals.size());
  pose_terms_update = std::make_unique<PoseTermsUpdate>(poses);  // `poses` is complete: its terms stay put
  ceres::Problem::Options problem_options;
  problem_options.evaluation_callback = pose_terms_update.get();
  problem_options.loss_function_ownership = ceres::DO_NOT_TAKE_OWNERSHIP;
  problem_options.cost_function_ownership = ceres::DO_NOT_TAKE_OWNERSHIP;
  problem = std::make_unique<ceres::Problem>(problem_options);
  for (const Residual& r : residuals) {
    if (options.automatic_differentiation)
      costs.emplace_back(new ceres::AutoDiffCostFunction<ReprojectionError, 2, 6, 3>(
          new ReprojectionError(r.unit_plane, r.fx)));
    else
      costs.emplace_back(new ReprojectionCost(r.unit_plane, r.fx, &poses[r.pose].terms));
    problem->AddResidualBlock(costs.back().get(), huber.get(), poses[r.pose].parameters.data(), xyz[r.point].data());
  }
  for (PoseBlock& pose : poses)
    if (held.count(pose.keyframe.get())) {
      problem->SetParameterBlockConstant(pose.parameters.data());
      ++result.fixed_keyframes;
    } else {
      ++result.optimized_keyframes;
    }
  for (size_t i = 0; i < points.size(); ++i) {
    ++result.points;
    if (observations_in_problem[i] < 2) {  // depth along the ray is unconstrained
      problem->SetParameterBlockConstant(xyz[i].data());
      ++result.fixed_points;
    }
  }
  result.residuals = int(residuals.size());
}

LocalBundleAdjustment::LocalBundleAdjustment(const std::vector<std::shared_ptr<map::Frame>>& core,
                                             const map::Map& map, const BundleAdjustmentOptions& options)
    : state_(std::make_unique<State>()) {
  const auto start = Clock::now();
  state_->options = options;
  state_->read(core, map);
  state_->result.solve_ms += msSince(start);
}

LocalBundleAdjustment::~LocalBundleAdjustment() = default;

void LocalBundleAdjustment::solve() {
  State& s = *state_;
  if (s.residuals.empty() || s.problem) return;
  const auto start = Clock::now();
  s.buildProblem();
  s.result.initial_rms_px = rms(s.squaredErrors());

  ceres::Solver::Options so;
  so.linear_solver_type = ceres::DENSE_SCHUR;
  so.max_num_iterations = s.options.max_iterations;
  so.num_threads = s.options.threads;
  so.logging_type = ceres::SILENT;
  // The points are eliminated first (the Schur complement leaves the poses' small dense
  // system): said here, Ceres does not search the problem's graph for that ordering, which
  // took a third of its preprocessing (docs/BENCHMARKS.md, fifteenth session).
  auto ordering = std::make_shared<ceres::ParameterBlockOrdering>();
  for (auto& p : s.xyz) ordering->AddElementToGroup(p.data(), 0);
  for (PoseBlock& pose : s.poses) ordering->AddElementToGroup(pose.parameters.data(), 1);
  so.linear_solver_ordering = ordering;
  ceres::Solver::Summary summary;
  ceres::Solve(so, s.problem.get(), &summary);
  s.result.iterations = int(summary.iterations.size());
  s.result.preprocessor_ms = 1e3 * summary.preprocessor_time_in_seconds;
  s.result.jacobian_ms = 1e3 * summary.jacobian_evaluation_time_in_seconds;
  s.result.residual_ms = 1e3 * summary.residual_evaluation_time_in_seconds;
  s.result.linear_solver_ms = 1e3 * summary.linear_solver_time_in_seconds;
  s.final_squared_errors = s.squaredErrors();
  s.result.final_rms_px = rms(s.final_squared_errors);
  s.result.solve_ms += msSince(start);
}

BundleAdjustmentResult LocalBundleAdjustment::writeBack(const map::Map& map) {
  State& s = *state_;
  const auto start = Clock::now();
  // Drops an observation, unless the map changed it meanwhile: its keyframe left the map, or
  // the feature no longer holds the point.
  const auto removeObservation = [&](map::MapPoint& point, map::Frame& keyframe, int feature) {
    if (!map.contains(&keyframe)) return;
    map::Feature& f = keyframe.features()[size_t(feature)];
    if (f.point.get() != &point) return;
    f.point.reset();
    point.removeObservation(&keyframe);
    // As when a keyframe goes (SVO removePtFrameRef): one observation left cannot place it.
    if (point.observations.size() < 2) point.type = map::PointType::Deleted;
    ++s.result.outliers_removed;
  };
  if (s.problem) {
    for (const PoseBlock& pose : s.poses)
      if (!s.held.count(pose.keyframe.get()) && map.contains(pose.keyframe.get()))
        pose.keyframe->setPose(poseFrom(pose.parameters));
    // BA's step, added to where the point is now: the tracker's structure optimisation may have
    // moved it during the solve, and that refinement is kept (a held point takes no step).
    for (size_t i = 0; i < s.points.size(); ++i)
      if (s.points[i]->type != map::PointType::Deleted)
        s.points[i]->position_world += geometry::Vec3(s.xyz[i][0], s.xyz[i][1], s.xyz[i][2]) - s.read_positions[i];
    // The observations that are still outliers.
    const double limit2 = s.options.outlier_px * s.options.outlier_px;
    for (size_t i = 0; i < s.residuals.size(); ++i) {
      if (s.final_squared_errors[i] <= limit2) continue;
      const State::Residual& r = s.residuals[i];
      removeObservation(*s.points[r.point], *s.poses[r.pose].keyframe, r.feature);
    }
  }
  for (const State::Behind& b : s.behind) removeObservation(*b.point, *b.keyframe, b.feature);
  s.result.solve_ms += msSince(start);
  return s.result;
}

BundleAdjustmentResult localBundleAdjustment(const std::vector<std::shared_ptr<map::Frame>>& core,
                                             const map::Map& map,
                                             const BundleAdjustmentOptions& options) {
  LocalBundleAdjustment ba(core, map, options);
  ba.solve();
  return ba.writeBack(map);
}

std::vector<std::shared_ptr<map::Frame>> coreKeyframes(const std::shared_ptr<map::Frame>& keyframe,
                                                       const map::Map& map, int n, int candidates) {
  // A point counts where the reprojector would try it: inside its border (SVO's 8 px).
  const int border_px = tracking::ReprojectorOptions{}.border_px;
  const auto& cam = keyframe->camera();
  // Nearest first: a point several keyframes observe is credited to the nearest of them, as
  // the reprojector projects each point once, for the first keyframe that holds it.
  auto overlapping = map.overlappingKeyframes(*keyframe, candidates);
  std::set<const map::MapPoint*> credited;
  std::map<const map::Frame*, int> projected;
  for (const auto& kf : overlapping)
    for (const map::Feature& f : kf->features()) {
      if (!f.observesMapPoint() || !credited.insert(f.point.get()).second) continue;
      const geometry::Vec3 p = keyframe->T_cam_world() * f.point->position_world;
      if (p.z() > 0 && cam.isInFrame(cam.project(p), border_px)) ++projected[kf.get()];
    }
  const auto projectedBy = [&](const std::shared_ptr<map::Frame>& kf) {
    const auto it = projected.find(kf.get());
    return it == projected.end() ? 0 : it->second;
  };
  std::stable_sort(overlapping.begin(), overlapping.end(),
                   [&](const auto& a, const auto& b) { return projectedBy(a) > projectedBy(b); });
  std::vector<std::shared_ptr<map::Frame>> core{keyframe};
  for (const auto& kf : overlapping) {
    if (int(core.size()) >= n) break;
    core.push_back(kf);
  }
  return core;
}

}  // namespace cnnsvo::mapping
