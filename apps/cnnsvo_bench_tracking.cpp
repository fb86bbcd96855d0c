// cnnsvo-bench-tracking: the tracking front end alone (tracking-only mode: keyframe points from
// exact depth) on a synthetic drive rendered in memory. Prints the per-frame error, keyframe
// count and time per frame (median over frames of each run, median over runs), as a table and,
// with --json, one JSON object on stdout.
#include <CLI/CLI.hpp>
#include <algorithm>
#include <optional>
#include <cmath>
#include <iostream>
#include <string>
#include <nlohmann/json.hpp>

#include "command_line.hpp"
#include "ground_truth_frame.hpp"
#include "parameters.hpp"
#include "progress_bar.hpp"
#include "cnnsvo/config/vo_parameters.hpp"
#include "cnnsvo/error.hpp"
#include "cnnsvo/synth/parametric_path.hpp"
#include "cnnsvo/synth/synthetic_drive.hpp"
#include "cnnsvo/depth/simulated_depth.hpp"
#include "cnnsvo/eval/alignment.hpp"
#include "cnnsvo/io/dataset.hpp"
#include "cnnsvo/mapping/vo_run.hpp"
#include "cnnsvo/tracking/tracking_only.hpp"
#include "cnnsvo/statistics.hpp"

using namespace cnnsvo;

namespace {
using json = nlohmann::json;

struct Options {
  int frames = 100, runs = 1, first = 0;
  std::string dataset, size = "1241x376", path = "curves", trajectory, params = "cnnsvo", config, faults;
  std::uint32_t seed = 1;
  double speed = 10.0;
  bool json = false, mapping = false;
  std::string prior = "cnn";
  bool frames_given = false;  // --frames on the command line (of a DATASET: at most its frames)
};


// One component of the per-frame time: its name and how to read it from a tracked frame.
struct Component {
  const char* name;
  double (*ms)(const tracking::TrackedFrame&);
};
const Component kComponents[] = {
    {"pyramid", [](const tracking::TrackedFrame& f) { return f.report.times.pyramid_ms; }},
    {"sparse_alignment", [](const tracking::TrackedFrame& f) { return f.report.times.sparse_alignment_ms; }},
    {"reprojection", [](const tracking::TrackedFrame& f) { return f.report.times.reprojection_ms; }},
    {"optimization", [](const tracking::TrackedFrame& f) { return f.report.times.optimization_ms; }},
    {"keyframe", [](const tracking::TrackedFrame& f) { return f.report.times.keyframe_ms; }},
    {"other",
     [](const tracking::TrackedFrame& f) {
       const auto& t = f.report.times;
       return std::max(0.0, f.ms - t.pyramid_ms - t.sparse_alignment_ms - t.reprojection_ms -
                                t.optimization_ms - t.keyframe_ms);
     }},
};

// Median over the runs of each run's median and 95th percentile, per component and in total.
struct TimeFigures {
  double median_ms = 0, p95_ms = 0;
};
TimeFigures timeFigures(const std::vector<tracking::TrackingRun>& runs,
                        double (*ms)(const tracking::TrackedFrame&)) {
  std::vector<double> medians, p95s;
  for (const auto& run : runs) {
    std::vector<double> v;
    for (const auto& f : run.frames) v.push_back(ms(f));
    medians.push_back(median(v));
    p95s.push_back(percentile(v, 95));
  }
  return {median(medians), median(p95s)};
}

synth::DriveOptions driveOptions(const Options& o) {
  synth::DriveOptions d;
  const cv::Size size = synth::parseImageSize(o.size);
  d.camera = synth::kittiLikeCamera(size.width, size.height);
  if (!o.trajectory.empty()) {
    d.poses = synth::trajectorySlice(o.trajectory, o.first, o.frames);
  } else {
    synth::PathOptions p;
    p.kind = synth::parsePathKind(o.path);
    p.frames = o.frames;
    p.speed_mps = o.speed;
    d.poses = synth::makeParametricPath(p);
  }
  d.seed = o.seed;
  d.formation.faults = synth::parseFaultSpec(o.faults);
  return d;
}

// The frames of the run, all in memory: images, ground-truth depth and poses, and the
// dataset's own depth prior where it has one.
struct Frames {
  std::string source;
  geometry::PinholeCamera camera = synth::kittiLikeCamera(16, 16);
  std::vector<cv::Mat> images, depth_gt, prior_depth;
  geometry::SE3Vector poses;
};

Frames renderFrames(const Options& o) {
  const synth::SyntheticDrive drive(driveOptions(o));
  Frames f;
  f.source = o.size;
  f.camera = drive.options().camera;
  apps::ProgressBar bar("rendering", drive.size());
  for (size_t i = 0; i < drive.size(); ++i) {
    synth::DriveFrame d = drive.render(int(i));
    f.images.push_back(d.image);
    f.depth_gt.push_back(d.depth);
    f.prior_depth.emplace_back();
    f.poses.push_back(drive.options().poses[i]);
    bar.update(i + 1);
  }
  return f;
}

// DATASET: every frame needs its ground-truth pose and depth (tracking-only builds keyframe
// points from it): a drive written by cnnsvo-synth, or any folder with depth_gt/.
Frames readFrames(const Options& o) {
  const auto dataset = io::openDataset(o.dataset);
  Frames f;
  f.source = dataset->name();
  f.camera = dataset->camera();
  if (dataset->size() == 0) throw InputError(o.dataset, "frames", "at least one frame");
  if (o.frames_given && size_t(o.frames) > dataset->size())
    throw InputError("--frames", std::to_string(o.frames), "at most the " + std::to_string(dataset->size()) +
                                                               " frames of " + o.dataset);
  const size_t count = std::min(dataset->size(), size_t(o.frames));
  apps::ProgressBar bar("reading", count);
  for (size_t i = 0; i < count; ++i) {
    apps::GroundTruthFrame d = apps::readGroundTruthFrame(*dataset, i, o.dataset);
    f.images.push_back(d.image);
    f.depth_gt.push_back(d.depth_gt);
    f.prior_depth.push_back(d.depth_prior);
    f.poses.push_back(d.T_world_cam);
    bar.update(i + 1);
  }
  return f;
}

int run(const Options& o) {
  const config::VoParameters params = apps::loadParameters(o.params, o.config, "cnnsvo-bench-tracking");
  if (o.runs < 1) throw InputError("--runs", std::to_string(o.runs), "at least 1");
  if (o.frames < 1) throw InputError("--frames", std::to_string(o.frames), "at least 1 frame");
  // Every frame is loaded (rendered) once, before the runs: that is not what is measured.
  const Frames frames = o.dataset.empty() ? renderFrames(o) : readFrames(o);
  const auto camera = std::make_shared<geometry::PinholeCamera>(frames.camera);
  // With --mapping the depth prior is the dataset's depth/ (a network's prediction) or the
  // simulated network (ground truth degraded as a CNN errs, about 10 % abs rel); tracking-only
  // uses the exact depth.
  std::vector<cv::Mat> prior_depth(frames.images.size());
  const mapping::PriorKind prior = mapping::parsePriorKind(o.prior);
  if (o.mapping) {
    const depth::SimulatedDepthPredictor simulated;
    for (size_t i = 0; i < frames.images.size(); ++i)
      prior_depth[i] = frames.prior_depth[i].empty() ? simulated.degrade(frames.depth_gt[i], int(i))
                                                     : frames.prior_depth[i];
  }
  tracking::SequenceAccess sequence;
  sequence.count = int(frames.images.size());
  sequence.read = [&](int i, cv::Mat& image, cv::Mat& depth, geometry::SE3& T) {
    image = frames.images[size_t(i)];
    depth = o.mapping ? prior_depth[size_t(i)] : frames.depth_gt[size_t(i)];
    T = frames.poses[size_t(i)];
  };

  std::vector<tracking::TrackingRun> runs;
  tracking::TrackingRun last;
  for (int r = 0; r < o.runs; ++r) {
    apps::ProgressBar bar("tracking run " + std::to_string(r + 1), frames.images.size());
    size_t done = 0;
    const auto tick = [&](const tracking::TrackedFrame&) { bar.update(++done); };
    if (o.mapping) {
      const mapping::VoRun vo = mapping::runMonocularVo(camera, params, prior, sequence, tick);
      last = vo.tracking;
      std::fprintf(o.json ? stderr : stdout,
                   "mapping: %d keyframes, %d seeds, %d converged, %d map points; local BA %d "
                   "runs, median %.1f ms, %d outlier observations removed\n",
                   vo.mapping.keyframes, vo.mapping.seeds_created, vo.mapping.seeds_converged,
                   vo.map_points, vo.mapping.ba_runs, median(vo.mapping.ba_ms),
                   vo.mapping.ba_outliers_removed);
    } else {
      last = tracking::runTrackingOnly(camera, params, sequence, tick);
    }
    runs.push_back(last);
  }
  const TimeFigures total = timeFigures(runs, [](const tracking::TrackedFrame& f) { return f.ms; });

  std::vector<double> errors;
  for (const auto& f : last.frames)
    if (f.report.result != tracking::FrameResult::Failure) errors.push_back(f.translation_error_m);
  const double final_error = last.frames.empty() ? 0 : last.frames.back().translation_error_m;
  FILE* out = o.json ? stderr : stdout;
  std::fprintf(out, "cnnsvo-bench-tracking: %d frames %s, parameters %s%s%s, %s\n", sequence.count,
               frames.source.c_str(), o.params.c_str(), o.config.empty() ? "" : " + ", o.config.c_str(),
               o.mapping ? ("depth filter with the " + o.prior + " prior (" +
                            (frames.prior_depth.empty() || frames.prior_depth[0].empty() ? "simulated network"
                                                                                         : "the dataset's depth/") +
                            ")").c_str()
                         : "tracking only (exact depth)");
  std::fprintf(out, "%-6s %-13s %-9s %7s %7s %9s %9s %8s\n", "frame", "stage", "result", "sparse",
               "matches", "err [mm]", "rot [deg]", "ms");
  for (const auto& f : last.frames)
    std::fprintf(out, "%-6d %-13s %-9s %7d %7d %9.1f %9.3f %8.1f%s%s\n", f.report.frame_id,
                 tracking::stageName(f.report.stage), tracking::resultName(f.report.result),
                 f.report.sparse_alignment_features, f.report.reprojected_matches,
                 f.translation_error_m * 1000, f.rotation_error_deg, f.ms,
                 f.report.failure.empty() ? "" : "  ", f.report.failure.c_str());
  // Figures of no tracked frame are none, not zero: a run that lost every frame must not read
  // as a perfect one.
  const auto mm = [](std::optional<double> m) {
    char text[32];
    if (!m) return std::string("-");
    std::snprintf(text, sizeof text, "%.1f mm", *m * 1000);
    return std::string(text);
  };
  const std::optional<double> median_error = errors.empty() ? std::nullopt : std::optional(median(errors));
  const std::optional<double> max_error =
      errors.empty() ? std::nullopt : std::optional(*std::max_element(errors.begin(), errors.end()));
  std::fprintf(out,
               "path %.1f m, keyframes %d (%.0f %%), failures %d; translation error of the %zu tracked frames: "
               "median %s, max %s; final frame %.1f mm (%.2f %% of the path)\n",
               last.path_length_m, last.keyframes, 100.0 * last.keyframes / std::max(1, sequence.count),
               last.failures, errors.size(), mm(median_error).c_str(), mm(max_error).c_str(), final_error * 1000,
               last.path_length_m > 0 ? 100 * final_error / last.path_length_m : 0.0);
  // Monocular with a network prior: the map takes the prior's scale. ATE after Sim3 alignment
  // of every tracked frame, and the scale that alignment found.
  std::vector<geometry::Vec3> est, ref;
  for (const auto& f : last.frames)
    if (f.report.result != tracking::FrameResult::Failure) {
      est.push_back(f.report.T_world_cam.translation());
      ref.push_back(f.T_world_cam_true.translation());
    }
  std::optional<double> ate_sim3, sim3_scale;
  std::string no_ate = "fewer than 3 tracked frames";
  if (est.size() >= 3) {
    try {
      const eval::PositionError e = eval::alignedPositionError(est, ref, true);
      ate_sim3 = e.rmse;
      sim3_scale = e.alignment.scale;
    } catch (const std::invalid_argument& e) {  // a straight path: rotation undetermined
      no_ate = e.what();
    }
  }
  if (ate_sim3)
    std::fprintf(out, "ATE (Sim3, tracked frames) %.1f mm (%.3f %% of the path), scale %.4f\n", *ate_sim3 * 1000,
                 last.path_length_m > 0 ? 100 * *ate_sim3 / last.path_length_m : 0.0, *sim3_scale);
  else
    std::fprintf(out, "ATE (Sim3, tracked frames): none (%s)\n", no_ate.c_str());
  std::fprintf(out, "tracking time per frame (one thread; median over %d run%s of each run's figure):\n",
               o.runs, o.runs == 1 ? "" : "s");
  std::fprintf(out, "  %-17s %9s %9s\n", "component", "median ms", "p95 ms");
  nlohmann::json breakdown = nlohmann::json::object();
  for (const Component& c : kComponents) {
    const TimeFigures t = timeFigures(runs, c.ms);
    std::fprintf(out, "  %-17s %9.2f %9.2f\n", c.name, t.median_ms, t.p95_ms);
    breakdown[c.name] = {{"median_ms", t.median_ms}, {"p95_ms", t.p95_ms}};
  }
  std::fprintf(out, "  %-17s %9.2f %9.2f   (target: median <= 5 ms)\n", "total", total.median_ms,
               total.p95_ms);
  if (o.json) {
    nlohmann::json frames_json = nlohmann::json::array();
    for (const auto& f : last.frames) {
      nlohmann::json frame{{"frame", f.report.frame_id},
                           {"stage", tracking::stageName(f.report.stage)},
                           {"result", tracking::resultName(f.report.result)},
                           {"matches", f.report.reprojected_matches},
                           {"translation_error_m", f.translation_error_m},
                           {"rotation_error_deg", f.rotation_error_deg},
                           {"ms", f.ms}};
      for (const Component& c : kComponents)  // "<component>_ms"; "other" is ms minus the rest
        if (std::string(c.name) != "other") frame[std::string(c.name) + "_ms"] = c.ms(f);
      frames_json.push_back(std::move(frame));
    }
    std::cout << nlohmann::json{{"frames", sequence.count},
                                {"source", frames.source},
                                {"size", std::to_string(frames.camera.width()) + "x" + std::to_string(frames.camera.height())},
                                {"parameters", o.params},
                                {"keyframes", last.keyframes},
                                {"failures", last.failures},
                                {"path_length_m", last.path_length_m},
                                {"tracked_frames", errors.size()},
                                {"median_translation_error_m", median_error ? json(*median_error) : json(nullptr)},
                                {"max_translation_error_m", max_error ? json(*max_error) : json(nullptr)},
                                {"final_translation_error_m", final_error},
                                {"median_ms", total.median_ms},
                                {"p95_ms", total.p95_ms},
                                {"breakdown", breakdown},
                                {"ate_sim3_m", ate_sim3 ? json(*ate_sim3) : json(nullptr)},
                                {"sim3_scale", sim3_scale ? json(*sim3_scale) : json(nullptr)},
                                {"mapping", o.mapping},
                                {"prior", o.prior},
                                {"runs", o.runs},
                                {"per_frame", frames_json},
                                {"version", apps::buildVersion()}}
                     .dump()
              << std::endl;
  }
  return 0;
}

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{"Time and judge the tracking front end alone on a synthetic drive"};
  Options o;
  auto* dataset_opt = app.add_option("DATASET", o.dataset,
                                     "folder with ground-truth poses and depth_gt/ (cnnsvo-synth); default: a drive "
                                     "rendered in memory");
  auto* frames_opt =
      app.add_option("--frames", o.frames, "frames of the drive (of DATASET: the first N)")->capture_default_str();
  // The rendered drive's options: a DATASET brings its own images and path.
  const auto rendered = [&](CLI::Option* option) { return option->excludes(dataset_opt); };
  rendered(app.add_option("--size", o.size, "image WIDTHxHEIGHT (KITTI-like camera, fx 718.856)")
               ->capture_default_str());
  rendered(app.add_option("--path", o.path, "parametric path: straight, curves or stop-and-go")
               ->capture_default_str());
  rendered(app.add_option("--speed", o.speed, "cruising speed of the parametric path [m/s]")
               ->capture_default_str());
  auto* trajectory_opt =
      rendered(app.add_option("--trajectory", o.trajectory, "KITTI poses file to drive along (instead of --path)"));
  app.add_option("--first", o.first, "first frame taken from --trajectory")->needs(trajectory_opt);
  app.add_option("--params", o.params, "parameter set: cnnsvo or svo")->capture_default_str();
  app.add_option("--config", o.config, "YAML file of parameters (vo_kitti.yaml names)");
  rendered(app.add_option("--faults", o.faults, "exposure faults, e.g. blank:40-45,overexpose:46-48"));
  rendered(app.add_option("--seed", o.seed, "scene and noise seed")->capture_default_str());
  app.add_option("--runs", o.runs, "timed runs (the median is reported)")->capture_default_str();
  auto* mapping_opt = app.add_flag("--mapping", o.mapping,
                                   "full VO: depth filter seeded from the simulated network instead of exact depth");
  app.add_option("--prior", o.prior, "seed prior with --mapping: cnn or svo")
      ->check(CLI::IsMember({"cnn", "svo"}))
      ->needs(mapping_opt)
      ->capture_default_str();
  app.add_flag("--json", o.json, "one JSON object on stdout, the table on stderr");
  if (const auto status = apps::parseCommandLine(app, argc, argv)) return *status;
  try {
    o.frames_given = frames_opt->count() > 0;
    return apps::stdoutStatus("cnnsvo-bench-tracking", run(o));
  } catch (const std::exception& e) {
    apps::closeProgressLine();
    std::cerr << "cnnsvo-bench-tracking: error: " << apps::errorMessage(e) << std::endl;
    return 2;
  }
}
