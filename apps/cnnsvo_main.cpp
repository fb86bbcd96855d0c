// cnnsvo: the main program. The VO pipeline lands with issues 5-7; until then it runs the
// built-in evaluation demo (no dataset argument) or checks that a dataset reads end to end.
#include <CLI/CLI.hpp>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <random>

#include "cnnsvo/error.hpp"
#include "cnnsvo/eval/report.hpp"
#include "cnnsvo/eval/trajectory_plot.hpp"
#include "cnnsvo/io/dataset.hpp"
#include "cnnsvo/synth/parametric_path.hpp"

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
  est.source = "built-in simulated monocular estimate";
  return est;
}

int runBuiltInEvaluation(const fs::path& out_dir) {
  std::cout << "cnnsvo: no dataset given: running the built-in evaluation demo (a parametric "
               "drive and a simulated monocular estimate; the VO pipeline is not built yet)\n";
  synth::PathOptions path;
  path.kind = synth::PathKind::Curves;
  path.frames = 600;
  io::Trajectory truth;
  truth.poses = synth::makeParametricPath(path);
  for (size_t i = 0; i < truth.size(); ++i) {
    truth.times.push_back(double(i) / path.rate_hz);
    truth.frame_indices.push_back(long(i));
  }
  truth.source = "built-in drive (curves, 600 frames at 10 Hz)";
  const double true_scale = 0.5;
  const io::Trajectory est = simulateMonocularEstimate(truth, true_scale, 7);

  fs::create_directories(out_dir);
  io::writeTrajectory((out_dir / "reference_kitti.txt").string(), truth, io::TrajectoryFormat::Kitti);
  io::writeTrajectory((out_dir / "frames_kitti.txt").string(), est, io::TrajectoryFormat::Kitti);
  io::writeTrajectory((out_dir / "frames_tum.txt").string(), est, io::TrajectoryFormat::Tum);

  eval::EvaluationOptions options;
  options.alignment = eval::AlignmentKind::Sim3;
  options.kitti_segments = true;
  options.rpe_delta = 10;
  const eval::Evaluation e = eval::evaluate(est, truth, options);
  eval::printTable(std::cout, e);
  std::cout << "simulated scale " << true_scale << ": Sim3 alignment recovered scale "
            << e.pair.alignment.scale << " (expected about " << 1.0 / true_scale << ")\n";

  nlohmann::json summary = eval::toJson(e);
  summary["simulated_scale"] = true_scale;
  std::ofstream((out_dir / "summary.json").string()) << summary.dump(2) << '\n';
  std::vector<geometry::Vec3> ref_p, est_p;
  for (const auto& T : truth.poses) ref_p.push_back(T.translation());
  for (const auto& T : e.pair.est) est_p.push_back(T.translation());
  eval::plotTopView((out_dir / "trajectory.png").string(),
                    {{"reference", ref_p, 60, 60, 60}, {"estimate (sim3 aligned)", est_p, 200, 90, 20}},
                    "built-in drive: ATE rmse " + std::to_string(e.ate.rmse) + " m");
  std::cout << "wrote " << out_dir.string()
            << "/{reference_kitti.txt, frames_kitti.txt, frames_tum.txt, summary.json, trajectory.png}\n";
  return 0;
}

void printProgress(size_t done, size_t total) {
  const int width = 40;
  const int filled = total ? int(width * done / total) : width;
  std::cerr << "\r[" << std::string(size_t(filled), '#') << std::string(size_t(width - filled), '.')
            << "] " << done << "/" << total << std::flush;
  if (done == total) std::cerr << '\n';
}

int checkDataset(const std::string& path, const io::DatasetOptions& options) {
  const auto dataset = io::openDataset(path, options);
  std::cout << dataset->name() << "\ncamera " << dataset->camera().describe() << "\nframes "
            << dataset->size() << '\n';
  size_t with_depth = 0;
  for (size_t i = 0; i < dataset->size(); ++i) {
    const io::DatasetFrame f = dataset->frame(i);  // throws on a bad image
    if (!f.depth.empty()) ++with_depth;
    if (i % 20 == 0 || i + 1 == dataset->size()) printProgress(i + 1, dataset->size());
  }
  std::cout << "all " << dataset->size() << " images read; " << with_depth
            << " frames with depth maps\n";
  if (const auto gt = dataset->groundTruth()) {
    double length = 0;
    for (size_t i = 1; i < gt->size(); ++i)
      length += (gt->poses[i].translation() - gt->poses[i - 1].translation()).norm();
    std::cout << "ground truth " << gt->size() << " poses, path length " << length << " m\n";
  } else {
    std::cout << "no ground truth\n";
  }
  std::cout << "the VO pipeline is not built yet (issues 5-7): nothing else to run\n";
  return 0;
}
}  // namespace

int main(int argc, char** argv) {
  CLI::App app{"CNN-SVO: monocular semi-direct visual odometry with CNN depth priors"};
  std::string dataset, format, camera, ground_truth, depth_dir, out = "cnnsvo-out";
  app.add_option("DATASET", dataset, "dataset folder (none: the built-in demo)");
  app.add_option("--format", format, "kitti, robotcar, tum, euroc or folder (default: detected)");
  app.add_option("--camera", camera, "camera YAML (rpg_svo keys)");
  app.add_option("--ground-truth", ground_truth, "ground-truth trajectory file");
  app.add_option("--depth-dir", depth_dir, "per-frame depth maps (depth_<i>.npy or %06d.png)");
  app.add_option("--out", out, "output folder")->capture_default_str();
  CLI11_PARSE(app, argc, argv);
  try {
    if (dataset.empty()) return runBuiltInEvaluation(out);
    io::DatasetOptions options;
    if (!format.empty()) options.format = io::parseDatasetFormat(format);
    options.camera_yaml = camera;
    options.ground_truth = ground_truth;
    options.depth_dir = depth_dir;
    return checkDataset(dataset, options);
  } catch (const std::exception& ex) {
    std::cerr << "\ncnnsvo: error: " << ex.what() << std::endl;
    return 2;
  }
}
