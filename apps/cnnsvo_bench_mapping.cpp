// cnnsvo-bench-mapping: the mapping side's costs. (1) Local bundle adjustment per call on a
// synthetic map of 5 core keyframes (plus 2 fixed) and about 1000 points with perturbed poses and
// points, median over runs; (2) depth-filter seed updates per millisecond on a rendered drive
// (one keyframe's seeds updated by the following frames, CNN and SVO priors).
#include <CLI/CLI.hpp>
#include <algorithm>
#include <chrono>
#include <iostream>
#include <nlohmann/json.hpp>
#include <random>

#include "command_line.hpp"
#include "cnnsvo/depth/simulated_depth.hpp"
#include "cnnsvo/error.hpp"
#include "cnnsvo/mapping/bundle_adjustment.hpp"
#include "cnnsvo/mapping/depth_filter.hpp"
#include "cnnsvo/synth/parametric_path.hpp"
#include "cnnsvo/synth/synthetic_drive.hpp"
#include "cnnsvo/statistics.hpp"

using namespace cnnsvo;
using geometry::SE3;
using geometry::SO3;
using geometry::Vec2;
using geometry::Vec3;

namespace {

// 7 keyframes 0.5 m apart and `n_points` points 5-30 m ahead, each seen by at least two of
// them and one of the 5 core ones (so every point is in the adjustment: the benchmark's point
// count is the BA's), observed exactly; then the last 5 keyframes and all points perturbed (3 cm / 0.3 deg, 5 cm).
struct BaScene {
  map::Map map;
  std::vector<std::shared_ptr<map::Frame>> keyframes;
};

std::unique_ptr<BaScene> makeBaScene(int n_points, unsigned seed) {
  constexpr int kKeyframes = 7;
  auto s = std::make_unique<BaScene>();
  auto cam = std::make_shared<geometry::PinholeCamera>(1241, 376, 718.856, 718.856, 620.5, 188);
  std::vector<SE3> T_cam_world;
  for (int k = 0; k < kKeyframes; ++k)
    T_cam_world.push_back(SE3(SO3::exp(Vec3(0, 0.01 * k, 0)), Vec3(0.05 * k, 0, 0.5 * k)).inverse());
  const auto visible = [&](const SE3& T, const Vec3& p) {
    const Vec3 c = T * p;
    return c.z() > 1 && cam->isInFrame(cam->project(c));
  };
  std::mt19937 rng(seed);
  std::uniform_real_distribution<double> ux(-10, 10), uy(-3, 1.5), uz(5, 30);
  std::vector<std::shared_ptr<map::MapPoint>> points;
  while (int(points.size()) < n_points) {
    const Vec3 position(ux(rng), uy(rng), uz(rng));
    int views = 0, core_views = 0;
    for (int k = 0; k < kKeyframes; ++k) {
      const bool seen = visible(T_cam_world[size_t(k)], position);
      views += seen;
      core_views += seen && k >= kKeyframes - 5;
    }
    if (views < 2 || core_views < 1) continue;  // the BA takes points its core keyframes see
    auto p = std::make_shared<map::MapPoint>();
    p->id = s->map.newPointId();
    p->position_world = position;
    points.push_back(p);
  }
  const cv::Mat blank(376, 1241, CV_8UC1, cv::Scalar(0));
  for (int k = 0; k < kKeyframes; ++k) {
    auto kf = std::make_shared<map::Frame>(k, k, cam, blank, 1);
    kf->setPose(T_cam_world[size_t(k)]);
    for (const auto& p : points) {
      if (!visible(kf->T_cam_world(), p->position_world)) continue;
      const Vec3 c = kf->T_cam_world() * p->position_world;
      map::Feature& f = kf->addFeature(cam->project(c), 0, 1);
      f.bearing = c.normalized();
      f.point = p;
    }
    s->map.addKeyframe(kf);
    s->keyframes.push_back(kf);
  }
  std::normal_distribution<double> n(0, 1);
  for (int k = 2; k < 7; ++k)
    s->keyframes[size_t(k)]->setPose(SE3(SO3::exp(Vec3(n(rng), n(rng), n(rng)) * 0.005),
                                         Vec3(n(rng), n(rng), n(rng)) * 0.03) *
                                     s->keyframes[size_t(k)]->T_cam_world());
  for (auto& p : points) p->position_world += Vec3(n(rng), n(rng), n(rng)) * 0.05;
  return s;
}

struct SeedFigures {
  double updates_per_ms = 0;
  int updates = 0, seeds = 0, converged = 0;
};

SeedFigures seedThroughput(mapping::PriorKind prior, const std::vector<synth::DriveFrame>& frames,
                           const synth::DriveOptions& drive) {
  auto cam = std::make_shared<geometry::PinholeCamera>(drive.camera);
  const auto frame = [&](int i) {
    auto f = std::make_shared<map::Frame>(i, i, cam, frames[size_t(i)].image, 5);
    f->setPose(drive.poses[size_t(i)].inverse());
    return f;
  };
  mapping::DepthFilterOptions o;
  o.prior = prior;
  mapping::DepthFilter filter(o);
  map::Map map;
  SeedFigures fig;
  const cv::Mat cnn = depth::SimulatedDepthPredictor().degrade(frames[0].depth, 0);
  const auto keyframe = frame(0);
  map.addKeyframe(keyframe);
  fig.seeds = filter.addKeyframe(keyframe, 12.0, 2.0, cnn);
  std::vector<std::shared_ptr<map::Frame>> later;
  for (size_t i = 1; i < frames.size(); ++i) later.push_back(frame(int(i)));
  const auto t0 = std::chrono::steady_clock::now();
  for (const auto& f : later) {
    const auto st = filter.updateSeeds(*f, map);
    fig.updates += st.updated + st.failed_matches;
    fig.converged += st.converged();
  }
  const double ms = std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();
  fig.updates_per_ms = ms > 0 ? fig.updates / ms : 0;
  return fig;
}

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{"Time local bundle adjustment and depth-filter seed updates"};
  int runs = 5, points = 1000;
  bool json = false;
  app.add_option("--runs", runs, "bundle-adjustment runs (median reported)")->capture_default_str();
  app.add_option("--points", points, "points of the bundle-adjustment map")->capture_default_str();
  app.add_flag("--json", json, "one JSON object on stdout, the table on stderr");
  if (const auto status = apps::parseCommandLine(app, argc, argv)) return *status;
  try {
    if (runs < 1) throw InputError("--runs", std::to_string(runs), "at least 1");
    // A million points is 40 times the figure's map; two billion ran out of memory.
    if (points < 10 || points > 1000000) throw InputError("--points", std::to_string(points), "10 to 1000000");
    // Analytic and automatic Jacobians on the same scenes, interleaved so that the machine's
    // load falls on both alike; their ratio is the figure to compare.
    std::vector<double> ba_ms, autodiff_ms, ratio, preprocessor_ms, jacobian_ms, residual_ms, linear_ms;
    mapping::BundleAdjustmentResult last;
    for (int r = 0; r < runs; ++r) {
      mapping::BundleAdjustmentOptions automatic;
      automatic.automatic_differentiation = true;
      auto scene = makeBaScene(points, unsigned(r + 1));
      auto twin = makeBaScene(points, unsigned(r + 1));
      const std::vector<std::shared_ptr<map::Frame>> core(scene->keyframes.begin() + 2, scene->keyframes.end());
      const std::vector<std::shared_ptr<map::Frame>> twin_core(twin->keyframes.begin() + 2, twin->keyframes.end());
      last = mapping::localBundleAdjustment(core, scene->map, {});
      ba_ms.push_back(last.solve_ms);
      preprocessor_ms.push_back(last.preprocessor_ms);
      jacobian_ms.push_back(last.jacobian_ms);
      residual_ms.push_back(last.residual_ms);
      linear_ms.push_back(last.linear_solver_ms);
      autodiff_ms.push_back(mapping::localBundleAdjustment(twin_core, twin->map, automatic).solve_ms);
      ratio.push_back(ba_ms.back() / autodiff_ms.back());
    }
    synth::DriveOptions drive;
    synth::PathOptions path;
    path.frames = 6;
    drive.poses = synth::makeParametricPath(path);
    const synth::SyntheticDrive renderer(drive);
    std::vector<synth::DriveFrame> frames;
    for (int i = 0; i < 6; ++i) frames.push_back(renderer.render(i));
    const SeedFigures cnn = seedThroughput(mapping::PriorKind::Cnn, frames, drive);
    const SeedFigures svo = seedThroughput(mapping::PriorKind::Svo, frames, drive);

    FILE* out = json ? stderr : stdout;
    std::fprintf(out, "local BA: %d core + %d fixed keyframes, %d points (%d fixed), %d residuals, "
                 "10 LM iterations max, one thread\n",
                 last.optimized_keyframes, last.fixed_keyframes, last.points, last.fixed_points, last.residuals);
    std::fprintf(out, "  median %.1f ms per call over %d runs (rms %.2f -> %.4f px in the last)\n",
                 median(ba_ms), runs, last.initial_rms_px, last.final_rms_px);
    std::fprintf(out, "  Ceres medians: preprocessor %.1f ms, Jacobians %.1f ms, residuals %.1f ms, "
                 "linear solver %.1f ms (%d iterations in the last)\n",
                 median(preprocessor_ms), median(jacobian_ms), median(residual_ms), median(linear_ms),
                 last.iterations);
    std::fprintf(out, "  with automatic differentiation: median %.1f ms; analytic / automatic median %.3f\n",
                 median(autodiff_ms), median(ratio));
    std::fprintf(out, "seed updates (1241x376, one keyframe, 5 frames at 1 m): CNN prior %.1f per ms "
                 "(%d updates of %d seeds, %d converged), SVO prior %.1f per ms (%d updates, %d converged)\n",
                 cnn.updates_per_ms, cnn.updates, cnn.seeds, cnn.converged, svo.updates_per_ms, svo.updates,
                 svo.converged);
    if (json)
      std::cout << nlohmann::json{{"version", apps::buildVersion()},
                                  {"ba_median_ms", median(ba_ms)},
                                  {"ba_autodiff_median_ms", median(autodiff_ms)},
                                  {"ba_analytic_over_autodiff", median(ratio)},
                                  {"ba_runs", runs},
                                  {"ba_breakdown_median_ms",
                                   {{"preprocessor", median(preprocessor_ms)},
                                    {"jacobians", median(jacobian_ms)},
                                    {"residuals", median(residual_ms)},
                                    {"linear_solver", median(linear_ms)}}},
                                  {"ba_points", last.points},
                                  {"ba_residuals", last.residuals},
                                  {"ba_core_keyframes", last.optimized_keyframes},
                                  {"seed_updates_per_ms_cnn", cnn.updates_per_ms},
                                  {"seed_updates_per_ms_svo", svo.updates_per_ms}}
                       .dump()
                << std::endl;
    return apps::stdoutStatus("cnnsvo-bench-mapping", 0);
  } catch (const std::exception& e) {
    std::cerr << "cnnsvo-bench-mapping: error: " << apps::errorMessage(e) << std::endl;
    return 2;
  }
}
