// cnnsvo: the main program. The VO pipeline lands with issues 5-7; until then it reads a
// dataset end to end (images, ground truth, depth maps, the simulated depth network on
// ground-truth depth) and evaluates a simulated monocular estimate of its ground truth. With no
// dataset it does this on the built-in synthetic drive, rendered on first use into a cache.
#include <CLI/CLI.hpp>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <random>

#include "cnnsvo/depth/simulated_depth.hpp"
#include "cnnsvo/error.hpp"
#include "cnnsvo/eval/report.hpp"
#include "cnnsvo/eval/trajectory_plot.hpp"
#include "cnnsvo/io/dataset.hpp"
#include "cnnsvo/synth/builtin_drive.hpp"
#include "cnnsvo/synth/synthetic_drive.hpp"
#include "progress_bar.hpp"

using namespace cnnsvo;
namespace fs = std::filesystem;

namespace {
// A monocular-like estimate of `truth`: every frame-to-frame motion is perturbed (so the error
// grows with distance, as odometry drift does), the whole is at scale `scale`, and expressed in
// a world frame rotated and shifted against the reference's.
io::Trajectory simulateMonocularEstimate(const io::Trajectory& truth, double scale,
                                         unsigned seed) {
  std::mt19937 rng(seed);
  std::normal_distribution<double> rot_noise(0.0, 6e-4), trans_noise(0.0, 0.02);
  const geometry::SE3 T_est_world(geometry::SO3::exp({0.1, -0.3, 0.05}), {5.0, -2.0, 1.0});
  io::Trajectory est = truth;
  geometry::SE3 T_world_cam = truth.poses.front();
  for (size_t i = 0; i < truth.size(); ++i) {
    if (i > 0) {
      const geometry::SE3 step = truth.poses[i - 1].inverse() * truth.poses[i];
      const geometry::Vec6 noise = (geometry::Vec6() << trans_noise(rng), trans_noise(rng),
                                    trans_noise(rng), rot_noise(rng), rot_noise(rng),
                                    rot_noise(rng)).finished();
      T_world_cam = T_world_cam * step * geometry::SE3::exp(noise);
      T_world_cam = geometry::SE3(T_world_cam.rotation().normalized(), T_world_cam.translation());
    }
    geometry::SE3 T = T_est_world * T_world_cam;
    T.translation() *= scale;
    est.poses[i] = T;
  }
  est.source = "simulated monocular estimate (ground truth + drift, scale " +
               std::to_string(scale) + "; not VO output)";
  return est;
}

struct DepthCheck {
  size_t frames = 0;
  double abs_rel = 0;  // mean over frames of the mean |d_sim - d_gt| / d_gt (finite gt < 80 m)
};

// Reads every frame (a bad image stops with its file name); on every 10th frame with
// ground-truth depth, measures the simulated depth network against it.
DepthCheck readAllFrames(const io::Dataset& dataset, size_t& with_depth) {
  depth::SimulatedDepthPredictor simulated;
  DepthCheck check;
  apps::ProgressBar bar("reading", dataset.size());
  for (size_t i = 0; i < dataset.size(); ++i) {
    const io::DatasetFrame f = dataset.frame(i);
    if (!f.depth.empty()) ++with_depth;
    if (!f.depth_gt.empty() && i % 10 == 0) {
      depth::FrameContext context{f.index, f.depth_gt, {}, dataset.name()};
      const cv::Mat d = simulated.predict(f.image, dataset.camera(), context);
      double sum = 0;
      size_t n = 0;
      for (int y = 0; y < d.rows; ++y)
        for (int x = 0; x < d.cols; ++x) {
          const float g = f.depth_gt.at<float>(y, x);
          if (!(g > 0 && g < 80)) continue;
          sum += std::abs(d.at<float>(y, x) - g) / g;
          ++n;
        }
      if (n) {
        check.abs_rel += sum / double(n);
        ++check.frames;
      }
    }
    bar.update(i + 1);
  }
  if (check.frames) check.abs_rel /= double(check.frames);
  return check;
}

std::vector<geometry::Vec3> positions(const std::vector<geometry::SE3>& poses) {
  std::vector<geometry::Vec3> p;
  for (const auto& T : poses) p.push_back(T.translation());
  return p;
}

int run(const std::string& path, const io::DatasetOptions& options, const fs::path& out_dir,
        bool builtin) {
  const auto dataset = io::openDataset(path, options);
  std::cout << dataset->name() << (builtin ? " (the built-in synthetic drive)" : "") << "\ncamera "
            << dataset->camera().describe() << "\nframes " << dataset->size() << '\n';
  size_t with_depth = 0;
  const DepthCheck depth_check = readAllFrames(*dataset, with_depth);
  std::cout << "all " << dataset->size() << " images read; " << with_depth
            << " frames with depth maps (SEQ/depth)\n";
  nlohmann::json summary;
  if (depth_check.frames) {
    std::cout << "depth prior: simulated depth network (ground truth degraded like a CNN, not a "
                 "network): mean absolute relative error "
              << depth_check.abs_rel * 100 << " % over " << depth_check.frames << " frames\n";
    summary["simulated_depth_abs_rel"] = depth_check.abs_rel;
  }
  const auto gt = dataset->groundTruth();
  if (!gt) {
    std::cout << "no ground truth: nothing to evaluate. The VO pipeline is not built yet "
                 "(issues 5-7).\n";
    return 0;
  }
  std::cout << "\nThe VO pipeline is not built yet (issues 5-7). Evaluating a SIMULATED "
               "monocular estimate of the ground truth instead (drift, scale 0.5):\n";
  const double true_scale = 0.5;
  const io::Trajectory est = simulateMonocularEstimate(*gt, true_scale, 7);
  fs::create_directories(out_dir);
  io::writeTrajectory((out_dir / "reference_kitti.txt").string(), *gt, io::TrajectoryFormat::Kitti);
  io::writeTrajectory((out_dir / "frames_kitti.txt").string(), est, io::TrajectoryFormat::Kitti);
  io::writeTrajectory((out_dir / "frames_tum.txt").string(), est, io::TrajectoryFormat::Tum);

  eval::EvaluationOptions eo;
  eo.alignment = eval::AlignmentKind::Sim3;
  eo.kitti_segments = true;
  eo.rpe_delta = 10;
  const eval::Evaluation e = eval::evaluate(est, *gt, eo);
  eval::printTable(std::cout, e);
  std::cout << "simulated scale " << true_scale << ": Sim3 alignment recovered scale "
            << e.pair.alignment.scale << " (expected about " << 1.0 / true_scale << ")\n";

  summary.update(eval::toJson(e));
  summary["simulated_scale"] = true_scale;
  summary["dataset"] = dataset->name();
  std::ofstream((out_dir / "summary.json").string()) << summary.dump(2) << '\n';
  eval::plotTopView((out_dir / "trajectory.png").string(),
                    {{"reference", positions(gt->poses), 60, 60, 60},
                     {"simulated estimate (sim3 aligned)", positions(e.pair.est), 200, 90, 20}},
                    "simulated estimate: ATE rmse " + std::to_string(e.ate.rmse) + " m");
  std::cout << "wrote " << out_dir.string()
            << "/{reference_kitti.txt, frames_kitti.txt, frames_tum.txt, summary.json, "
               "trajectory.png}\n";
  return 0;
}
}  // namespace

int main(int argc, char** argv) {
  CLI::App app{"CNN-SVO: monocular semi-direct visual odometry with CNN depth priors"};
  std::string dataset, format, camera, ground_truth, depth_dir, out = "cnnsvo-out", cache_dir,
      builtin_size = "1241x376";
  int builtin_frames = 300;
  app.add_option("DATASET", dataset, "dataset folder (none: the built-in synthetic drive)");
  app.add_option("--format", format, "kitti, robotcar, tum, euroc or folder (default: detected)");
  app.add_option("--camera", camera, "camera YAML (rpg_svo keys)");
  app.add_option("--ground-truth", ground_truth, "ground-truth trajectory file");
  app.add_option("--depth-dir", depth_dir, "per-frame depth maps (depth_<i>.npy or %06d.png)");
  app.add_option("--out", out, "output folder")->capture_default_str();
  app.add_option("--cache-dir", cache_dir, "cache of the built-in drive (default: " +
                                               synth::defaultCacheRoot() + ")");
  app.add_option("--builtin-size", builtin_size, "image size of the built-in drive")
      ->capture_default_str();
  app.add_option("--builtin-frames", builtin_frames, "frames of the built-in drive")
      ->capture_default_str();
  CLI11_PARSE(app, argc, argv);
  try {
    io::DatasetOptions options;
    if (!format.empty()) options.format = io::parseDatasetFormat(format);
    options.camera_yaml = camera;
    options.ground_truth = ground_truth;
    options.depth_dir = depth_dir;
    const bool builtin = dataset.empty();
    if (builtin) {
      synth::BuiltinDriveSpec spec;
      const cv::Size size = synth::parseImageSize(builtin_size, "--builtin-size");
      spec.width = size.width;
      spec.height = size.height;
      if (builtin_frames < 2)
        throw InputError("--builtin-frames", std::to_string(builtin_frames), "at least 2");
      spec.frames = builtin_frames;
      const std::string root = cache_dir.empty() ? synth::defaultCacheRoot() : cache_dir;
      std::cout << "cnnsvo: no dataset given: using the built-in synthetic drive "
                << synth::builtinDriveName(spec) << " (cache " << root << ")\n";
      apps::ProgressBar bar("rendering the built-in drive (first use)", size_t(spec.frames));
      dataset = synth::ensureBuiltinDrive(spec, root, [&](size_t d, size_t) { bar.update(d); });
    }
    return run(dataset, options, out, builtin);
  } catch (const std::exception& ex) {
    std::cerr << "\ncnnsvo: error: " << ex.what() << std::endl;
    return 2;
  }
}
