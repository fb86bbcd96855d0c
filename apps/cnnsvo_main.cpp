// cnnsvo: the main program. Runs the monocular VO over a dataset as the system runs it
// (DESIGN.md): the tracker on this thread, the depth network on a depth-worker thread, the
// depth filter and local bundle adjustment on the mapper thread, joined by bounded queues; or
// with --sync the same stages in order on one thread (repeatable bit for bit). Writes the
// trajectories, the map, timings and an evaluation against the ground truth when there is one.
// With no dataset it runs on the built-in synthetic drive, rendered on first use into a cache,
// with the simulated depth network as the prior (and says so).
#include <CLI/CLI.hpp>
#include <chrono>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <optional>
#include <sstream>

#include "command_line.hpp"
#include "interrupt.hpp"
#include "output_folder.hpp"
#include "cnnsvo/config/vo_parameters.hpp"
#include "cnnsvo/depth/predictor_factory.hpp"
#include "cnnsvo/gpu/error.hpp"
#include "cnnsvo/error.hpp"
#include "cnnsvo/eval/error_plot.hpp"
#include "cnnsvo/eval/report.hpp"
#include "cnnsvo/eval/alignment.hpp"
#include "cnnsvo/eval/trajectory_plot.hpp"
#include "cnnsvo/io/dataset.hpp"
#include "cnnsvo/io/trajectory_io.hpp"
#include "cnnsvo/mapping/vo_run.hpp"
#include "cnnsvo/pipeline/system.hpp"
#include "cnnsvo/synth/builtin_drive.hpp"
#include "cnnsvo/synth/synthetic_drive.hpp"
#include "parameters.hpp"
#include "progress_bar.hpp"
#include "system_run.hpp"
#include "size_option.hpp"

using namespace cnnsvo;
namespace fs = std::filesystem;

namespace {

struct RunOptions {
  std::string depth;  // vulkan, cpu, simulated, gt, files; empty: simulated with ground-truth depth, else files
  std::string prior = "cnn", params = "cnnsvo", config, init = "depth";
  depth::PredictorSpec network;  // weights, net size, device (vulkan, cpu)
  bool synchronous = false;
  double playback_rate = 0;  // 0: as fast as possible
  fs::path out;
  bool builtin = false;
  bool net_size_given = false, depth_dir_given = false;  // options that only some backends use
};

bool isNetwork(depth::DepthBackend b) { return b == depth::DepthBackend::Vulkan || b == depth::DepthBackend::Cpu; }

// The backend of the depth prior: first what the options alone decide, then checked against
// what the dataset has (frame 0 is read only then: its depth maps may be what is wrong).
depth::DepthBackend chooseBackend(const RunOptions& o, const io::Dataset& dataset) {
  if (o.prior == "cnn" && o.init == "klt")
    throw InputError("--init", "klt", "--prior svo (the CNN prior needs the map at the network's scale, "
                     "which the depth initialisation gives)");
  // SVO without any network: its seeds take the SVO prior and its first map comes from KLT, so
  // no depth is ever asked, and a dataset without depth maps runs as it is.
  const bool asks_no_depth = o.prior == "svo" && o.init == "klt";
  std::optional<io::DatasetFrame> first;
  const auto firstFrame = [&]() -> const io::DatasetFrame& {
    if (!first) first = dataset.frame(0);
    return *first;
  };
  std::string name = o.depth;
  if (name.empty())
    name = asks_no_depth ? "none" : o.depth_dir_given || firstFrame().depth_gt.empty() ? "files" : "simulated";
  const depth::DepthBackend backend = depth::parseDepthBackend(name);
  if (backend == depth::DepthBackend::None && !asks_no_depth)
    throw InputError("--depth", "none", "--prior svo with --init klt (the CNN prior and the depth "
                     "initialisation need a depth prior)");
  // Network options without the network: the run would not use them, and the user meant to.
  const bool network = isNetwork(backend);
  const char* unused = !o.network.weights.empty() ? "--weights"
                       : o.network.random_seed    ? "--random-weights"
                       : o.net_size_given         ? "--net-size"
                       : o.network.network.flip   ? "--flip"
                                                  : nullptr;
  if (!network && unused)
    throw InputError(unused, "", "--depth vulkan or cpu (the depth prior of this run is " + name + ")");
  // The CPU twin runs on no Vulkan device either.
  if (o.network.device && backend != depth::DepthBackend::Vulkan)
    throw InputError("--device", "", "--depth vulkan (the depth prior of this run is " + name + ")");
  if (o.depth_dir_given && backend != depth::DepthBackend::Files)
    throw InputError("--depth-dir", "", "--depth files (the depth prior of this run is " + name + ")");
  if (backend != depth::DepthBackend::None) apps::requireDepthFor(
      backend, "--depth", "--depth-dir", "--depth vulkan or cpu with --weights, or --prior svo --init klt", dataset,
      firstFrame());
  return backend;
}

void writePly(const fs::path& path, const std::vector<geometry::Vec3>& points) {
  std::ostringstream ply;
  ply << "ply\nformat ascii 1.0\nelement vertex " << points.size()
      << "\nproperty float x\nproperty float y\nproperty float z\nend_header\n";
  for (const auto& p : points) ply << float(p.x()) << ' ' << float(p.y()) << ' ' << float(p.z()) << '\n';
  apps::writeTextFile(path, ply.str());
}

std::vector<geometry::Vec3> positions(const std::vector<geometry::SE3>& poses) {
  std::vector<geometry::Vec3> p;
  for (const auto& T : poses) p.push_back(T.translation());
  return p;
}

// The frames where tracking was lost and how it recovered, as log.json lists them.
struct TrackingEvents {
  nlohmann::json losses = nlohmann::json::array(), recoveries = nlohmann::json::array();
  int recoveries_by_depth = 0;
  std::vector<int> restarts;  // frames the first map was started again from
};

TrackingEvents trackingEvents(const apps::RunRecord& record) {
  TrackingEvents e;
  for (const auto& report : record.reports) {
    if (report.initialisation_restarted) e.restarts.push_back(report.frame_id);
    if (report.result == tracking::FrameResult::Failure)
      e.losses.push_back({{"frame", report.frame_id}, {"stage", tracking::stageName(report.stage)},
                          {"why", report.failure}});
    if (!report.relocalized()) continue;
    const bool by_depth = report.recovery == tracking::FrameReport::Recovery::DepthPrior;
    e.recoveries_by_depth += by_depth;
    e.recoveries.push_back({{"frame", report.frame_id}, {"by", by_depth ? "depth prior" : "closest keyframe"}});
  }
  return e;
}

// Every file a run writes into --out (errors.png only where there is a ground truth).
const std::vector<std::string> kOutputs = {"keyframes_tum.txt", "keyframes_kitti.txt", "frames_tum.txt",
                                           "frames_kitti.txt",  "map.ply",             "log.json",
                                           "summary.json",      "trajectory.png",      "errors.png"};

// --out may hold no input: an output named like the ground truth, the camera or the config
// file would replace it, and in a folder of images (the folder format, which reads every
// image there) the run's PNG files would be frames to the next run.
void requireOutFolderHoldsNoInput(const RunOptions& o, const std::string& path, const io::DatasetOptions& d) {
  apps::requireNoOutputIsAnInput(o.out, kOutputs, "--out",
                                 {{"--ground-truth", d.ground_truth}, {"--camera", d.camera_yaml}, {"--config", o.config}});
  if (apps::isImagesFolder(o.out, path, d))
    throw InputError("--out", o.out.string(),
                     "a folder other than the images' (the run's PNG files would be read as frames)");
  // Where a run that an error stops writes (partialFolder), checked before the run: found after
  // it, the run's outputs and the reason it stopped would both be lost.
  std::error_code ec;
  const fs::path partial = o.out / "partial";
  const fs::file_status status = fs::symlink_status(partial, ec);
  if (fs::exists(status) && !fs::is_directory(status))
    throw InputError(partial.string(), "folder",
                     "a folder (not a file or a link) for the outputs of a run an error stops, or nothing");
}

// The trajectories (world = the first camera) and the map.
void writeTrajectoriesAndMap(const apps::RunRecord& record, apps::OutputSet& out) {
  const io::Trajectory frames = record.frameTrajectory();
  const io::Trajectory keyframes = record.keyframeTrajectory();
  apps::writeTrajectory(out, "frames_kitti.txt", frames, io::TrajectoryFormat::Kitti);
  apps::writeTrajectory(out, "frames_tum.txt", frames, io::TrajectoryFormat::Tum);
  apps::writeTrajectory(out, "keyframes_kitti.txt", keyframes, io::TrajectoryFormat::KittiTime);
  apps::writeTrajectory(out, "keyframes_tum.txt", keyframes, io::TrajectoryFormat::Tum);
  out.write("map.ply", [&](const fs::path& path) { writePly(path, record.points_world); });
}

// Why a threaded run's depth worker skipped keyframes, and what would give them their depth
// maps: a network slower than the camera (lavapipe takes seconds) or frames read faster than
// the camera delivered them.
void printSkippedKeyframesHint(const apps::RunRecord& record, const RunOptions& o) {
  std::vector<double> intervals_ms;
  for (size_t i = 1; i < record.times.size(); ++i)
    intervals_ms.push_back(1000.0 * (record.times[i] - record.times[i - 1]));
  const double frame_ms = intervals_ms.empty() ? 0.0 : cnnsvo::median(intervals_ms);
  const double network_ms = record.stats.inference_ms.empty() ? 0.0 : cnnsvo::median(record.stats.inference_ms);
  if (frame_ms > 0 && network_ms > frame_ms)
    std::cout << "  (the depth prior takes " << std::lround(network_ms) << " ms per keyframe, the camera "
              << std::lround(frame_ms) << " ms per frame: keyframes arriving while it works take the SVO "
              << "prior; a GPU, or --sync (every keyframe waits for its map), gives each its depth map)\n";
  else if (o.playback_rate <= 0)
    std::cout << "  (frames were read faster than the camera delivers them; --playback-rate 1 paces them "
                 "at their timestamps, as in the vehicle)\n";
}

void printRunSummary(const apps::RunRecord& record, const RunOptions& o, const TrackingEvents& events) {
  const pipeline::SystemStats& stats = record.stats;
  std::cout << record.reports.size() << " frames, " << record.keyframes.size() << " keyframes, "
            << record.points_world.size() << " map points; tracking median " << cnnsvo::median(record.track_ms)
            << " ms/frame, depth prior "
            << (stats.inference_ms.empty() ? std::string("never asked")
                                           : "median " + std::to_string(cnnsvo::median(stats.inference_ms)) + " ms/keyframe")
            << (stats.mapper.ba_runs ? ", local BA median " + std::to_string(cnnsvo::median(stats.mapper.ba_ms)) + " ms" : "")
            << '\n';
  if (!o.synchronous && !stats.map_wait_ms.empty())
    std::cout << "the tracker waited for the map's lock: median "
              << cnnsvo::median(stats.map_wait_ms) << " ms, longest "
              << *std::max_element(stats.map_wait_ms.begin(), stats.map_wait_ms.end()) << " ms per frame\n";
  if (!o.synchronous)
    std::cout << "asynchronous depth: " << stats.late_depth_maps << " depth maps arrived after later frames ("
              << stats.replayed_frames << " frames replayed"
              << (stats.replay_frames_missed > 0
                      ? ", " + std::to_string(stats.replay_frames_missed) + " older than the replay window missed"
                      : std::string())
              << "), " << stats.depth_requests_dropped
              << " keyframes skipped by the network (SVO prior)\n";
  if (!o.synchronous && stats.depth_requests_dropped > 0) printSkippedKeyframesHint(record, o);
  const auto& losses = events.losses;
  if (losses.empty())
    std::cout << "tracking: every frame tracked\n";
  else
    std::cout << "tracking lost (X) on " << losses.size() << " frames, first at frame "
              << losses.front()["frame"] << ": " << losses.front()["why"].get<std::string>() << '\n';
  const auto& recoveries = events.recoveries;
  if (!recoveries.empty())
    std::cout << "tracking recovered " << recoveries.size() << (recoveries.size() == 1 ? " time: " : " times: ")
              << recoveries.size() - size_t(events.recoveries_by_depth) << " by the closest keyframe, "
              << events.recoveries_by_depth << " by new points from the depth prior\n";
  if (!events.restarts.empty())
    std::cout << "the first map was started again " << events.restarts.size()
              << (events.restarts.size() == 1 ? " time" : " times") << ", first at frame " << events.restarts.front()
              << ", last at frame " << events.restarts.back() << " (its earlier keyframes are not in the outputs)\n";
}

// A run whose map never got past its first keyframe gives no trajectory to speak of, however
// many frames it "tracked": said on stderr, where a script's log shows it.
void warnWithoutAMap(const apps::RunRecord& record, const TrackingEvents& events) {
  if (record.reports.empty() || record.keyframes.size() >= 2) return;
  std::cerr << "cnnsvo: warning: no map: " << record.keyframes.size() << " keyframe(s) after "
            << record.reports.size() << " frames";
  if (!events.restarts.empty())
    std::cerr << "; the first map was started again on " << events.restarts.size() << " frames (it needs "
              << "init_min_tracked points still in view; small images have too few corners)";
  if (!events.losses.empty()) std::cerr << "; the last loss: " << events.losses.back()["why"].get<std::string>();
  std::cerr << std::endl;
}

nlohmann::json stoppedEarly(const apps::RunRecord& record) {
  return record.stopped_early.empty() ? nlohmann::json(nullptr) : nlohmann::json(record.stopped_early);
}

nlohmann::json logJson(const apps::RunRecord& record, const RunOptions& o, depth::DepthBackend backend,
                       const TrackingEvents& events) {
  const pipeline::SystemStats& stats = record.stats;
  return {{"version", apps::buildVersion()},
          {"frames", record.reports.size()},
          {"frames_in_dataset", record.frames_in_dataset},
          {"stopped_early", stoppedEarly(record)},
          {"keyframes", record.keyframes.size()},
          {"map_points", record.points_world.size()},
          {"mode", o.synchronous ? "synchronous" : "threaded"},
          {"playback_rate", o.playback_rate},
          {"initialisation", o.init},
          {"depth_prior", depth::backendName(backend)},
          {"timings_ms",
           {{"tracking_per_frame_median", cnnsvo::median(record.track_ms)},
            {"tracking_per_frame_mean", apps::mean(record.track_ms)},
            {"depth_prior_per_keyframe_median", cnnsvo::median(stats.inference_ms)},
            {"depth_prior_calls", stats.inference_ms.size()},
            {"seeding_per_keyframe_median", cnnsvo::median(stats.mapper.seeding_ms)},
            {"seed_update_per_frame_median", cnnsvo::median(stats.mapper.update_ms)},
            {"local_ba_median", cnnsvo::median(stats.mapper.ba_ms)},
            {"local_ba_runs", stats.mapper.ba_runs}}},
          {"depth",
           {{"keyframes_seeded", stats.keyframes_seeded},
            {"maps_applied", stats.depth_maps},
            {"late_maps", stats.late_depth_maps},
            {"replayed_frames", stats.replayed_frames},
            {"replay_frames_missed", stats.replay_frames_missed},
            {"requests_skipped", stats.depth_requests_dropped},
            {"blocking_requests", stats.blocking_depth_requests},
            {"failures", stats.depth_failures},
            {"first_failure", stats.first_depth_failure}}},
          {"seeds_created", stats.mapper.seeds_created},
          {"seeds_with_depth_prior", stats.mapper.seeds_with_depth_prior},
          {"seeds_without_depth_prior", stats.mapper.seeds_without_depth_prior},
          {"seeds_converged", stats.mapper.seeds_converged},
          {"tracking_losses", events.losses},
          {"tracking_recoveries", events.recoveries},
          {"initialisation_restarts", events.restarts}};
}

// The frames where tracking was lost, as X marks where their poses (CNN-SVO's constant velocity)
// put them, moved by the keyframes' alignment: the plot then shows where a run went blind.
void addLostFrames(const apps::RunRecord& record, const eval::Similarity& alignment, std::vector<eval::PlotSeries>& plot) {
  eval::PlotSeries lost{"", {}, 40, 40, 220, true};
  for (const auto& report : record.reports)
    if (report.result == tracking::FrameResult::Failure) lost.positions.push_back(alignment.apply(report.T_world_cam.translation()));
  if (lost.positions.empty()) return;
  lost.label = "tracking lost (" + std::to_string(lost.positions.size()) + " frames)";
  plot.push_back(std::move(lost));
}

// What evaluateAndPlot did: whether errors.png was written, and why the keyframes could not be
// evaluated against the ground truth (empty when they were, or there was none).
struct EvaluationOutcome {
  bool errors_plotted = false;
  std::string error;
};

// The keyframes against the ground truth, if any: table, summary fields, errors.png; then the
// top view. A ground truth that cannot be aligned with the keyframes (fewer than three within
// its time span, a collinear path) is reported and the run's outputs are written all the same.
EvaluationOutcome evaluateAndPlot(const apps::RunRecord& record, const std::optional<io::Trajectory>& gt,
                                  apps::OutputSet& out, nlohmann::json& summary) {
  std::vector<eval::PlotSeries> plot;
  std::string title = "cnnsvo keyframes";
  EvaluationOutcome outcome;
  const io::Trajectory kf_traj = record.keyframeTrajectory();
  std::optional<eval::Evaluation> evaluation, metric;
  // Every run without an evaluation says why (a script then reads this key, not a missing one).
  if (!gt) summary["evaluation_skipped"] = "no ground truth (the dataset has none; --ground-truth names a file)";
  try {
    evaluation = apps::evaluateKeyframes(record, gt ? &*gt : nullptr);
    // The network gives the map its scale; SE3 alignment shows how metric that made it.
    if (evaluation) metric = apps::evaluateKeyframes(record, &*gt, eval::AlignmentKind::SE3);
  } catch (const InputError& e) {
    // Named by the ground truth's file: the keyframes are the run's own, the file is the input.
    outcome.error = "keyframes not evaluated against " + (gt ? gt->source : std::string("the ground truth")) +
                    ": " + e.what();
    summary["evaluation_error"] = outcome.error;
  }
  if (const auto& e = evaluation; e && metric) {
    std::cout << "\nkeyframes against the ground truth (Sim3 alignment):\n";
    eval::printTable(std::cout, *e);
    std::cout << "keyframe ATE " << e->ate.rmse << " m, scale " << e->pair.alignment.scale
              << "; without scale correction (SE3) " << metric->ate.rmse << " m\n";
    summary.update(eval::toJson(*e));
    summary["keyframe_ate_rmse"] = e->ate.rmse;
    summary["keyframe_ate_rmse_se3"] = metric->ate.rmse;
    plot.push_back({"reference", positions(gt->poses), 60, 60, 60});
    plot.push_back({"keyframes (Sim3 aligned)", positions(e->pair.est), 200, 90, 20});
    addLostFrames(record, e->pair.alignment, plot);
    title = "cnnsvo keyframes: ATE rmse " + std::to_string(e->ate.rmse) + " m (Sim3)";
    out.write("errors.png", [&](const fs::path& path) {
      eval::plotErrorAlongPath(path.string(), {eval::errorCurve(e->pair, "keyframes (Sim3 aligned)", 200, 90, 20)},
                               "cnnsvo keyframes: position error after Sim3 alignment");
    });
    outcome.errors_plotted = true;
  } else if (!kf_traj.poses.empty()) {
    if (gt && outcome.error.empty())
      summary["evaluation_skipped"] = std::to_string(kf_traj.poses.size()) +
                                      " keyframe(s): the Sim3 alignment needs at least 3";
    plot.push_back({"keyframes", positions(kf_traj.poses), 200, 90, 20});
    addLostFrames(record, eval::Similarity{}, plot);
  } else {
    if (gt && outcome.error.empty()) summary["evaluation_skipped"] = "no keyframe: the map never started";
    plot.push_back({"frames (no keyframe: not initialised)", positions(record.frameTrajectory().poses), 200, 90, 20});
    title = "cnnsvo: no keyframe";
  }
  out.write("trajectory.png", [&](const fs::path& path) { eval::plotTopView(path.string(), plot, title); });
  return outcome;
}

// Where a run that an error stopped writes the frames it did: OUT/partial/, so that the files of
// an earlier run in OUT stay whole (an interrupted run writes into OUT: the user asked for the
// frames done).
fs::path partialFolder(const fs::path& out, const std::string& stopped_because) {
  const fs::path folder = out / "partial";
  std::error_code made, is;
  fs::create_directories(folder, made);
  if (!fs::is_directory(fs::symlink_status(folder, is)))
    throw InputError(folder.string(), "folder",
                     "a folder for the outputs of the stopped run (" +
                         (made ? made.message() : std::string("something else is in its place")) +
                         "; the run stopped because: " + stopped_because + ")");
  return folder;
}

// A run that wrote into OUT leaves no stopped run's files in OUT/partial/ to be taken for its own
// (a link there is left alone: its files are not the run's to remove).
void removeStalePartial(const fs::path& out) {
  const fs::path folder = out / "partial";
  std::error_code ec;
  if (!fs::is_directory(fs::symlink_status(folder, ec))) return;
  for (const auto& name : kOutputs) fs::remove(folder / name, ec);
  fs::remove(folder, ec);  // only if nothing else is in it
}

// Warnings and the exit status once every output is written: 2 for a frame that could not be
// read or failed depth predictions, 128 + the signal for an interrupted run. `written`: the
// folder the outputs went to.
int reportEnd(const apps::RunRecord& record, mapping::PriorKind prior, const apps::InterruptRequest& interrupt,
              const fs::path& written) {
  // A depth prior that is mostly NaN or non-positive where the seeds are is a broken source (the
  // seeds fall back to the SVO prior one by one, so the run itself goes on).
  const auto& stats = record.stats;
  const auto& mapper = stats.mapper;
  if (prior == mapping::PriorKind::Cnn && 2 * mapper.seeds_without_depth_prior > mapper.seeds_created)
    std::cerr << "cnnsvo: warning: " << mapper.seeds_without_depth_prior << " of " << mapper.seeds_created
              << " seeds found no positive finite depth at their pixel in the depth prior and took the SVO "
                 "prior: check the depth maps"
              << std::endl;
  // Said however the run ends (an interrupt, an error), after what ended it: the keyframes
  // whose prediction failed went on with the SVO prior. Not twice where that failure, the
  // tracker's wait for a re-seeding, is what stopped the run.
  const bool only_the_stop = record.stopped_by_error && stats.depth_failures == 1 &&
                             record.stopped_early.find(stats.first_depth_failure) != std::string::npos;
  const auto reportDepthFailures = [&] {
    if (stats.depth_failures == 0 || only_the_stop) return;
    std::cerr << "cnnsvo: error: " << stats.depth_failures
              << " depth predictions failed (those keyframes took the SVO prior); the first: "
              << stats.first_depth_failure << std::endl;
  };
  if (!record.stopped_early.empty()) {
    const std::string frames = std::to_string(record.reports.size()) + " of " +
                               std::to_string(record.frames_in_dataset) + " frames";
    const std::string kept = "the outputs hold its first " + frames;
    if (record.stopped_by_error) {
      std::cerr << "cnnsvo: error: " << record.stopped_early << " (the run stopped there; the outputs of its first "
                << frames << " are in " << written.string() << ")" << std::endl;
      reportDepthFailures();
      return 2;
    }
    std::cerr << "cnnsvo: " << record.stopped_early << "; " << kept << std::endl;
    reportDepthFailures();
    return interrupt.exitStatus();
  }
  // After the last frame (while the depth worker finished its keyframes or the outputs were
  // written): the run and its outputs are whole, the status still says it was interrupted.
  if (interrupt.requested()) {
    std::cerr << "cnnsvo: " << interrupt.signalName() << " after the last frame; the outputs are complete"
              << std::endl;
    reportDepthFailures();
    return interrupt.exitStatus();
  }
  reportDepthFailures();
  return stats.depth_failures > 0 ? 2 : 0;
}

pipeline::SystemOptions systemOptions(const RunOptions& o) {
  pipeline::SystemOptions so;
  so.parameters = apps::loadParameters(o.params, o.config, "cnnsvo");
  so.prior = mapping::parsePriorKind(o.prior);
  so.synchronous = o.synchronous;
  so.initialisation = tracking::parseInitialisation(o.init);
  return so;
}

void printRunHeader(const RunOptions& o, const depth::DepthPredictor& predictor, mapping::PriorKind prior) {
  std::cout << "depth prior: " << predictor.describe() << "; seeds start from the "
            << (prior == mapping::PriorKind::Cnn ? "CNN" : "SVO") << " prior; parameters "
            << o.params << (o.config.empty() ? "" : " + " + o.config) << "; first map from "
            << (o.init == "klt" ? "KLT + homography" : "the depth prior") << "; "
            << (o.synchronous ? "synchronous (one thread, repeatable)"
                              : "threaded (tracking, depth worker, mapper)")
            << (o.playback_rate > 0 ? "; frames paced at " + std::to_string(o.playback_rate) + " x their timestamps"
                                    : std::string())
            << '\n';
}

int run(const std::string& path, const io::DatasetOptions& dataset_options, const RunOptions& o,
        const pipeline::SystemOptions& system_options) {
  const auto dataset = io::openDataset(path, dataset_options);
  if (dataset->size() < 2) throw InputError(path, "frames", "at least 2 images");
  std::cout << dataset->name() << (o.builtin ? " (the built-in synthetic drive)" : "") << "\ncamera "
            << dataset->camera().describe() << "\nframes " << dataset->size() << '\n';
  depth::PredictorSpec spec = o.network;
  spec.backend = chooseBackend(o, *dataset);
  // Frame 0 is read before the run with any prior (chooseBackend reads it only for a depth
  // prior): an unreadable first image is then an error naming it, before anything is written,
  // not a run of no frames whose plot has no poses.
  if (spec.backend == depth::DepthBackend::None) dataset->frame(0);
  requireOutFolderHoldsNoInput(o, path, dataset_options);
  auto predictor = depth::makeDepthPredictor(spec);
  // KITTI's default camera, and every format without --color, is read grey: the network then
  // sees R = G = B, which it was not trained on (CNN-SVO online feeds the colour camera). The
  // built-in drive is rendered grey: nothing better to give it.
  if (isNetwork(spec.backend) && !dataset_options.color && !o.builtin)
    std::cerr << "cnnsvo: warning: the network reads the grey images (monodepth was trained on colour "
                 "ones; --color reads colour where the dataset has it)" << std::endl;
  const bool from_ground_truth = predictor->fromGroundTruth();
  printRunHeader(o, *predictor, system_options.prior);
  const auto gt = dataset->groundTruth();  // before the run: a bad ground-truth file costs nothing

  apps::ProgressBar bar("cnnsvo", dataset->size());
  const apps::InterruptRequest interrupt;
  apps::RunControl control;
  control.progress = [&](size_t done) { bar.update(done); };
  control.playback_rate = o.playback_rate;
  control.long_wait = [](const std::string& line) {
    apps::closeProgressLine();
    std::cerr << "cnnsvo: warning: " << line << std::endl;
  };
  control.stop_reason = [&] {
    if (!interrupt.requested()) return std::string();
    apps::closeProgressLine();
    std::cerr << "cnnsvo: " << interrupt.signalName()
              << ": finishing the frames in hand and writing the outputs (again to quit at once)" << std::endl;
    return "interrupted by " + interrupt.signalName();
  };
  const apps::RunRecord record = apps::runSystem(*dataset, system_options, std::move(predictor), control);
  apps::closeProgressLine();

  const TrackingEvents events = trackingEvents(record);
  const fs::path out_folder = record.stopped_by_error ? partialFolder(o.out, record.stopped_early) : o.out;
  apps::OutputSet out(out_folder, kOutputs);
  writeTrajectoriesAndMap(record, out);
  printRunSummary(record, o, events);
  const std::string log = logJson(record, o, spec.backend, events).dump(2) + '\n';
  out.write("log.json", [&](const fs::path& path) { apps::writeTextFile(path, log); });
  nlohmann::json summary = {{"version", apps::buildVersion()},
                            {"dataset", dataset->name()},
                            {"prior", o.prior},
                            {"parameters", o.params},
                            {"depth_prior", depth::backendName(spec.backend)},
                            {"depth_from_ground_truth", from_ground_truth},
                            {"mode", o.synchronous ? "synchronous" : "threaded"},
                            {"playback_rate", o.playback_rate},
                            {"tracking_losses", events.losses.size()},
                            {"initialisation_restarts", events.restarts.size()},
                            {"keyframes", record.keyframes.size()},
                            {"frames", record.reports.size()},
                            {"frames_in_dataset", record.frames_in_dataset},
                            {"stopped_early", stoppedEarly(record)},
                            // Where the CNN prior came from (the other keyframes took the SVO prior).
                            {"keyframes_with_depth_map", record.stats.depth_maps},
                            {"depth_requests_skipped", record.stats.depth_requests_dropped},
                            {"depth_failures", record.stats.depth_failures}};
  const EvaluationOutcome evaluation = evaluateAndPlot(record, gt, out, summary);
  out.write("summary.json", [&](const fs::path& path) { apps::writeTextFile(path, summary.dump(2) + '\n'); });
  out.commit();
  if (!record.stopped_by_error) removeStalePartial(o.out);
  std::cout << "wrote " << out_folder.string()
            << "/{keyframes_tum.txt, keyframes_kitti.txt, frames_tum.txt, frames_kitti.txt, map.ply, "
               "log.json, summary.json, trajectory.png"
            << (evaluation.errors_plotted ? ", errors.png" : "") << "}\n";
  warnWithoutAMap(record, events);
  const int status = reportEnd(record, system_options.prior, interrupt, out_folder);
  if (evaluation.error.empty()) return status;
  std::cerr << "cnnsvo: error: " << evaluation.error << " (the run's outputs are written)" << std::endl;
  return status == 0 ? 2 : status;
}
}  // namespace

int main(int argc, char** argv) {
  CLI::App app{"CNN-SVO: monocular semi-direct visual odometry with CNN depth priors"};
  std::string dataset, format, camera, ground_truth, depth_dir, out = "cnnsvo-out", cache_dir,
      builtin_size = "1241x376";
  RunOptions ro;
  int builtin_frames = 300;
  auto* dataset_option = app.add_option("DATASET", dataset, "dataset folder (none: the built-in synthetic drive)");
  app.add_option("--format", format, "kitti, robotcar, tum, euroc or folder (default: detected)");
  app.add_option("--camera", camera, "camera YAML (rpg_svo keys)");
  app.add_option("--ground-truth", ground_truth, "ground-truth trajectory file");
  bool color = false;
  app.add_flag("--color", color,
               "KITTI: the colour camera (image_2, calibration P2): the network reads the colour "
               "image, tracking its grey version");
  app.add_option("--depth-dir", depth_dir, "per-frame depth maps (depth_<i>.npy or %06d.png)");
  app.add_option("--out", out, "output folder")->capture_default_str();
  app.add_option("--depth", ro.depth,
                 "depth prior: vulkan or cpu (the monodepth network; --weights or --random-weights), "
                 "simulated (ground truth degraded like a CNN), gt, files (SEQ/depth or --depth-dir), "
                 "none (only --prior svo --init klt, which ask no depth); default none for --prior svo "
                 "--init klt, else files with --depth-dir, else simulated where SEQ/depth_gt exists, else files")
      ->check(CLI::IsMember({"vulkan", "cpu", "simulated", "gt", "files", "none"}));
  std::string net_size = "512x256";
  std::uint32_t random_seed = 0;
  auto* weights_opt = app.add_option("--weights", ro.network.weights,
                                     "network weights (safetensors, e.g. from cnnsvo-convert)");
  auto* seed_opt = app.add_option("--random-weights", random_seed,
                                  "deterministic random network weights from SEED (no trained file)");
  weights_opt->excludes(seed_opt);
  auto* net_size_opt =
      app.add_option("--net-size", net_size, "network input size WxH, multiples of 64")->capture_default_str();
  app.add_flag("--flip", ro.network.network.flip,
               "monodepth's post-processing: also run the mirrored image and blend the two "
               "(CNN-SVO online; twice the network's time per keyframe)");
  std::uint32_t device = 0;
  auto* device_opt = app.add_option("--device", device, "Vulkan device index (default: the best one)");
  app.add_option("--init", ro.init,
                 "first map: depth (from the depth prior, CNN-SVO) or klt (SVO's KLT + homography, "
                 "no depth; arbitrary scale)")
      ->check(CLI::IsMember({"depth", "klt"}))
      ->capture_default_str();
  app.add_flag("--sync", ro.synchronous,
               "synchronous mode: every stage in order on one thread (repeatable)");
  app.add_option("--playback-rate", ro.playback_rate,
                 "feed the frames at this factor of their timestamps' pace (1: as the camera took "
                 "them, the depth worker's budget in a vehicle); 0: as fast as possible")
      ->capture_default_str();
  app.add_option("--prior", ro.prior, "seed prior: cnn or svo")->check(CLI::IsMember({"cnn", "svo"}))
      ->capture_default_str();
  app.add_option("--params", ro.params, "parameter set: cnnsvo or svo")
      ->check(CLI::IsMember({"cnnsvo", "svo"}))
      ->capture_default_str();
  app.add_option("--config", ro.config, "YAML file of parameters (vo_kitti.yaml names)");
  // The built-in drive's options mean nothing with a DATASET: refused, not ignored.
  app.add_option("--cache-dir", cache_dir, "cache of the built-in drive (default: " +
                                               synth::defaultCacheRoot() + ")")
      ->excludes(dataset_option);
  app.add_option("--builtin-size", builtin_size, "image size of the built-in drive")
      ->capture_default_str()
      ->excludes(dataset_option);
  app.add_option("--builtin-frames", builtin_frames, "frames of the built-in drive")
      ->capture_default_str()
      ->excludes(dataset_option);
  if (const auto status = apps::parseCommandLine(app, argc, argv)) return *status;
  try {
    io::DatasetOptions options;
    if (!format.empty()) options.format = io::parseDatasetFormat(format);
    options.camera_yaml = camera;
    options.ground_truth = ground_truth;
    options.color = color;
    options.depth_dir = depth_dir;
    apps::prepareOutputFolder(out, "--out");  // before any work, so a bad path costs nothing
    // Values refused before the built-in drive is rendered or a network is built.
    std::tie(ro.network.net_width, ro.network.net_height) = apps::parseSize(net_size, "--net-size");
    apps::requirePlaybackRateOption(ro.playback_rate);
    // An empty DATASET (an unset shell variable, quoted) is refused by parseCommandLine: it is
    // not "no dataset", which runs the built-in drive.
    const bool builtin = dataset.empty();
    const pipeline::SystemOptions system_options = systemOptions(ro);  // the parameters read once
    if (builtin) {
      synth::BuiltinDriveSpec spec;
      const cv::Size size = synth::parseImageSize(builtin_size, "--builtin-size");
      if (size.width < 16)  // read back as a KITTI sequence, cropped to a multiple of 16
        throw InputError("--builtin-size", builtin_size, "at least 16 px wide");
      spec.width = size.width;
      spec.height = size.height;
      // The grid the run will refuse, refused before the drive is rendered (read back as KITTI,
      // the width is cropped to a multiple of 16).
      tracking::requireGridForTheFirstMap(
          size.width / 16 * 16, size.height,
          tracking::FrameHandlerOptions{system_options.parameters, system_options.initialisation});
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
    if (*seed_opt) ro.network.random_seed = random_seed;
    if (*device_opt) ro.network.device = device;
    ro.net_size_given = net_size_opt->count() > 0;
    ro.depth_dir_given = !depth_dir.empty();
    return apps::stdoutStatus("cnnsvo", run(dataset, options, ro, system_options));
  } catch (const std::exception& ex) {
    apps::closeProgressLine();
    std::cerr << "cnnsvo: error: " << apps::errorMessage(ex) << std::endl;
    return 2;
  }
}
