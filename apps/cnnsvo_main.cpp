// cnnsvo: the main program. Runs the monocular VO (tracking, depth filter seeded from a depth
// prior, local bundle adjustment) over a dataset, synchronously on one thread (the threaded
// system is issue 7), and writes the trajectories, the map and an evaluation against the ground
// truth when there is one. With no dataset it runs on the built-in synthetic drive, rendered on
// first use into a cache, with the simulated depth network as the prior.
#include <CLI/CLI.hpp>
#include <filesystem>
#include <fstream>
#include <iostream>

#include "cnnsvo/config/vo_parameters.hpp"
#include "cnnsvo/depth/simulated_depth.hpp"
#include "cnnsvo/error.hpp"
#include "cnnsvo/eval/report.hpp"
#include "cnnsvo/eval/trajectory_plot.hpp"
#include "cnnsvo/io/dataset.hpp"
#include "cnnsvo/io/trajectory_io.hpp"
#include "cnnsvo/mapping/vo_run.hpp"
#include "cnnsvo/synth/builtin_drive.hpp"
#include "cnnsvo/synth/synthetic_drive.hpp"
#include "progress_bar.hpp"

using namespace cnnsvo;
namespace fs = std::filesystem;

namespace {

struct RunOptions {
  std::string depth;  // simulated, gt, files; empty: simulated with ground-truth depth, else files
  std::string prior = "cnn", params = "cnnsvo", config;
  fs::path out;
  bool builtin = false;
};

// Where the depth prior of every frame comes from.
enum class PriorSource { Simulated, GroundTruth, Files };

PriorSource choosePriorSource(const RunOptions& o, const io::Dataset& dataset) {
  const io::DatasetFrame first = dataset.frame(0);
  std::string name = o.depth;
  if (name.empty()) name = !first.depth_gt.empty() ? "simulated" : "files";
  if (name == "simulated" || name == "gt") {
    if (first.depth_gt.empty())
      throw InputError(dataset.name(), "depth_gt", "ground-truth depth maps (SEQ/depth_gt/) for --depth " + name);
    return name == "gt" ? PriorSource::GroundTruth : PriorSource::Simulated;
  }
  if (name == "files") {
    if (first.depth.empty())
      throw InputError(dataset.name(), "depth", "depth maps (SEQ/depth/ or --depth-dir) for --depth files");
    return PriorSource::Files;
  }
  throw InputError("--depth", name, "simulated, gt or files");
}

io::Trajectory trajectoryOf(const std::vector<geometry::SE3>& poses, const std::vector<double>& times,
                            const std::vector<long>& indices, const std::string& source) {
  io::Trajectory t;
  t.poses = poses;
  t.times = times;
  t.frame_indices = indices;
  t.source = source;
  return t;
}

void writePly(const fs::path& path, const std::vector<geometry::Vec3>& points) {
  std::ofstream out(path);
  if (!out) throw InputError(path.string(), "file", "a writable file");
  out << "ply\nformat ascii 1.0\nelement vertex " << points.size()
      << "\nproperty float x\nproperty float y\nproperty float z\nend_header\n";
  for (const auto& p : points) out << float(p.x()) << ' ' << float(p.y()) << ' ' << float(p.z()) << '\n';
}

std::vector<geometry::Vec3> positions(const std::vector<geometry::SE3>& poses) {
  std::vector<geometry::Vec3> p;
  for (const auto& T : poses) p.push_back(T.translation());
  return p;
}

double median(std::vector<double> v) {
  if (v.empty()) return 0;
  std::sort(v.begin(), v.end());
  return v[v.size() / 2];
}

int run(const std::string& path, const io::DatasetOptions& dataset_options, const RunOptions& o) {
  const auto dataset = io::openDataset(path, dataset_options);
  if (dataset->size() < 2) throw InputError(path, "frames", "at least 2 images");
  std::cout << dataset->name() << (o.builtin ? " (the built-in synthetic drive)" : "") << "\ncamera "
            << dataset->camera().describe() << "\nframes " << dataset->size() << '\n';
  config::VoParameters params = config::namedParameters(o.params);
  if (!o.config.empty()) {
    std::vector<std::string> warnings;
    params = config::loadVoParameters(o.config, params, warnings);
    for (const auto& w : warnings) std::cerr << "cnnsvo: warning: " << w << '\n';
  }
  const mapping::PriorKind prior = mapping::parsePriorKind(o.prior);
  const PriorSource source = choosePriorSource(o, *dataset);
  std::cout << "depth prior: "
            << (source == PriorSource::Simulated
                    ? "simulated depth network (ground truth degraded like a CNN errs, not a network)"
                    : source == PriorSource::GroundTruth ? "ground-truth depth" : "depth map files")
            << "; seeds start from the " << (prior == mapping::PriorKind::Cnn ? "CNN" : "SVO")
            << " prior; parameters " << o.params << (o.config.empty() ? "" : " + " + o.config) << '\n';

  const auto camera = std::make_shared<geometry::PinholeCamera>(dataset->camera());
  depth::SimulatedDepthPredictor simulated;
  const auto gt = dataset->groundTruth();
  // Ground truth per frame index, when the dataset has it for every frame.
  std::vector<double> times(dataset->size());
  tracking::SequenceAccess seq;
  seq.count = int(dataset->size());
  seq.has_truth = gt && gt->size() == dataset->size();
  seq.read = [&](int i, cv::Mat& image, cv::Mat& depth, geometry::SE3& T) {
    const io::DatasetFrame f = dataset->frame(size_t(i));
    image = f.image;
    times[size_t(i)] = f.timestamp;
    if (f.T_world_cam_gt) T = *f.T_world_cam_gt;
    switch (source) {
      case PriorSource::Simulated:
        depth = simulated.predict(f.image, *camera, depth::FrameContext{f.index, f.depth_gt, {}, f.image_path});
        break;
      case PriorSource::GroundTruth: depth = f.depth_gt; break;
      case PriorSource::Files: depth = f.depth; break;
    }
  };
  apps::ProgressBar bar("cnnsvo", dataset->size());
  size_t done = 0;
  const mapping::VoRun vo = mapping::runMonocularVo(camera, params, prior, seq,
                                                    [&](const tracking::TrackedFrame&) { bar.update(++done); });

  // Outputs: world = the first camera.
  fs::create_directories(o.out);
  std::vector<geometry::SE3> frame_poses, kf_poses;
  std::vector<double> kf_times;
  std::vector<long> frame_indices, kf_indices;
  nlohmann::json losses = nlohmann::json::array();
  std::vector<double> track_ms;
  for (const auto& f : vo.tracking.frames) {
    frame_poses.push_back(f.report.T_world_cam);
    frame_indices.push_back(f.report.frame_id);
    track_ms.push_back(f.ms);
    if (f.report.result == tracking::FrameResult::Failure)
      losses.push_back({{"frame", f.report.frame_id}, {"stage", tracking::stageName(f.report.stage)},
                        {"why", f.report.failure}});
  }
  for (const auto& k : vo.keyframes) {
    kf_poses.push_back(k.T_world_cam);
    kf_times.push_back(times[size_t(k.frame)]);
    kf_indices.push_back(k.frame);
  }
  const io::Trajectory frames_traj = trajectoryOf(frame_poses, times, frame_indices, "cnnsvo frames");
  const io::Trajectory kf_traj = trajectoryOf(kf_poses, kf_times, kf_indices, "cnnsvo keyframes");
  io::writeTrajectory((o.out / "frames_kitti.txt").string(), frames_traj, io::TrajectoryFormat::Kitti);
  io::writeTrajectory((o.out / "frames_tum.txt").string(), frames_traj, io::TrajectoryFormat::Tum);
  io::writeTrajectory((o.out / "keyframes_kitti.txt").string(), kf_traj, io::TrajectoryFormat::KittiTime);
  io::writeTrajectory((o.out / "keyframes_tum.txt").string(), kf_traj, io::TrajectoryFormat::Tum);
  writePly(o.out / "map.ply", vo.points_world);

  std::cout << vo.tracking.frames.size() << " frames, " << vo.keyframes.size() << " keyframes, "
            << vo.map_points << " map points; tracking median " << median(track_ms) << " ms/frame"
            << (vo.mapping.ba_runs ? ", local BA median " + std::to_string(median(vo.mapping.ba_ms)) + " ms" : "")
            << '\n';
  if (losses.empty())
    std::cout << "tracking: every frame tracked\n";
  else
    std::cout << "tracking lost (X) on " << losses.size() << " frames, first at frame "
              << losses.front()["frame"] << ": " << losses.front()["why"].get<std::string>() << '\n';

  nlohmann::json log = {{"frames", vo.tracking.frames.size()},
                        {"keyframes", vo.keyframes.size()},
                        {"map_points", vo.map_points},
                        {"tracking_ms_median", median(track_ms)},
                        {"local_ba_runs", vo.mapping.ba_runs},
                        {"local_ba_ms_median", median(vo.mapping.ba_ms)},
                        {"seeds_created", vo.mapping.seeds_created},
                        {"seeds_converged", vo.mapping.seeds_converged},
                        {"tracking_losses", losses}};
  std::ofstream((o.out / "log.json").string()) << log.dump(2) << '\n';

  nlohmann::json summary = {{"dataset", dataset->name()}, {"prior", o.prior}, {"parameters", o.params},
                            {"tracking_losses", losses.size()}};
  std::vector<eval::PlotSeries> plot;
  std::string title = "cnnsvo keyframes";
  if (gt && kf_traj.size() >= 3) {
    eval::EvaluationOptions eo;
    eo.alignment = eval::AlignmentKind::Sim3;
    const eval::Evaluation e = eval::evaluate(kf_traj, *gt, eo);
    std::cout << "\nkeyframes against the ground truth (Sim3 alignment):\n";
    eval::printTable(std::cout, e);
    std::cout << "keyframe ATE " << e.ate.rmse << " m, scale " << e.pair.alignment.scale << '\n';
    summary.update(eval::toJson(e));
    summary["keyframe_ate_rmse"] = e.ate.rmse;
    plot.push_back({"reference", positions(gt->poses), 60, 60, 60});
    plot.push_back({"keyframes (Sim3 aligned)", positions(e.pair.est), 200, 90, 20});
    title = "cnnsvo keyframes: ATE rmse " + std::to_string(e.ate.rmse) + " m (Sim3)";
  } else if (!kf_poses.empty()) {
    plot.push_back({"keyframes", positions(kf_poses), 200, 90, 20});
  } else {
    plot.push_back({"frames (no keyframe: not initialised)", positions(frame_poses), 200, 90, 20});
    title = "cnnsvo: no keyframe";
  }
  std::ofstream((o.out / "summary.json").string()) << summary.dump(2) << '\n';
  eval::plotTopView((o.out / "trajectory.png").string(), plot, title);
  std::cout << "wrote " << o.out.string()
            << "/{keyframes_tum.txt, keyframes_kitti.txt, frames_tum.txt, frames_kitti.txt, map.ply, "
               "log.json, summary.json, trajectory.png}\n";
  return 0;
}
}  // namespace

int main(int argc, char** argv) {
  CLI::App app{"CNN-SVO: monocular semi-direct visual odometry with CNN depth priors"};
  std::string dataset, format, camera, ground_truth, depth_dir, out = "cnnsvo-out", cache_dir,
      builtin_size = "1241x376";
  RunOptions ro;
  int builtin_frames = 300;
  app.add_option("DATASET", dataset, "dataset folder (none: the built-in synthetic drive)");
  app.add_option("--format", format, "kitti, robotcar, tum, euroc or folder (default: detected)");
  app.add_option("--camera", camera, "camera YAML (rpg_svo keys)");
  app.add_option("--ground-truth", ground_truth, "ground-truth trajectory file");
  app.add_option("--depth-dir", depth_dir, "per-frame depth maps (depth_<i>.npy or %06d.png)");
  app.add_option("--out", out, "output folder")->capture_default_str();
  app.add_option("--depth", ro.depth,
                 "depth prior: simulated (ground truth degraded like a CNN), gt, files (SEQ/depth or "
                 "--depth-dir); default simulated where SEQ/depth_gt exists, else files")
      ->check(CLI::IsMember({"simulated", "gt", "files"}));
  app.add_option("--prior", ro.prior, "seed prior: cnn or svo")->check(CLI::IsMember({"cnn", "svo"}))
      ->capture_default_str();
  app.add_option("--params", ro.params, "parameter set: cnnsvo or svo")
      ->check(CLI::IsMember({"cnnsvo", "svo"}))
      ->capture_default_str();
  app.add_option("--config", ro.config, "YAML file of parameters (vo_kitti.yaml names)");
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
    ro.out = out;
    ro.builtin = builtin;
    return run(dataset, options, ro);
  } catch (const std::exception& ex) {
    std::cerr << "\ncnnsvo: error: " << ex.what() << std::endl;
    return 2;
  }
}
