#pragma once
// A dataset through the System, shared by cnnsvo (one run, every output) and cnnsvo-suite
// (many runs, tables): the frames fed in order, what came back collected, and the keyframe
// trajectory evaluated against the ground truth as the paper does (Sim3 keyframe ATE, scale).
#include <functional>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "cnnsvo/depth/predictor_factory.hpp"
#include "cnnsvo/eval/report.hpp"
#include "cnnsvo/io/dataset.hpp"
#include "cnnsvo/mapping/vo_run.hpp"
#include "cnnsvo/pipeline/system.hpp"
#include "cnnsvo/statistics.hpp"
#include "output_folder.hpp"

namespace cnnsvo::apps {

// What a run produced, in input order.
struct RunRecord {
  std::vector<tracking::FrameReport> reports;
  std::vector<double> times, track_ms;
  pipeline::SystemStats stats;
  std::vector<mapping::KeyframePose> keyframes;  // every keyframe of the run, by frame
  std::vector<geometry::Vec3> points_world;  // every map point of the run (mapPointPositions)
  double wall_s = 0;
  size_t frames_in_dataset = 0;
  // Why the run ended before the dataset did (empty: it did not): the error of the frame that
  // could not be read or tracked (a depth prior the tracker waited for, the mapper's error), or
  // the signal that asked it to stop. What came before is all here.
  std::string stopped_early;
  bool stopped_by_error = false;  // an error, not a stop request

  int trackingLosses() const;
  io::Trajectory frameTrajectory() const;
  io::Trajectory keyframeTrajectory() const;
};

// The slowest playback: a thousandth of the camera's pace (slower gains nothing, and a factor
// near 0 would make the waits overflow).
constexpr double kMinPlaybackRate = 1e-3;

// Throws InputError(source, field, ...) unless `rate` is 0 (as fast as possible) or a finite
// factor of the timestamps' pace of at least kMinPlaybackRate.
void requirePlaybackRate(double rate, const std::string& source, const std::string& field);
// The same for the programs' --playback-rate, naming the value as given.
void requirePlaybackRateOption(double rate);

// Throws InputError naming the dataset unless its first frame has what `backend` reads:
// ground-truth depth for simulated and gt, depth maps for files. `option` is how the user named
// the backend ("--depth", "depth"), `folder_option` how a depth folder is given, and
// `no_depth_files` how to run without depth maps (a dataset that has none: the network, or
// SVO's own start), said when the depth maps are missing.
void requireDepthFor(depth::DepthBackend backend, const std::string& option, const std::string& folder_option,
                     const std::string& no_depth_files, const io::Dataset& dataset, const io::DatasetFrame& first);

struct RunControl {
  // Called with the number of frames done after each frame.
  std::function<void(size_t)> progress;
  // > 0 paces the frames by their timestamps (1: as the camera delivered them, so the depth
  // worker has the budget a vehicle gives it; 2: twice as fast); 0: as fast as the tracker takes
  // them.
  double playback_rate = 0;
  // Asked before each frame; a non-empty answer (why) ends the feeding there.
  std::function<std::string()> stop_reason;
  // Told, before a paced wait of more than kLongWaitS for one frame, a line saying how long and
  // why (a pause in the recording, or a broken timestamp), so that a run that seems to hang
  // says what it waits for.
  std::function<void(const std::string&)> long_wait;
};
inline constexpr double kLongWaitS = 10;

// Feeds the frames to the system (the tracker on this thread; the depth worker and the mapper
// on theirs unless options.synchronous) and collects the map after finish(). A frame that cannot
// be read (InputError) or tracked (an error out of the system) or a stop request ends the
// feeding; the frames before it are finished and collected as usual and the record says why it
// stopped. A stop requested once every frame was fed (while finish() drains the depth worker)
// does not cut the run short: the caller's stop request says it came.
RunRecord runSystem(const io::Dataset& dataset, pipeline::SystemOptions options,
                    std::unique_ptr<depth::DepthPredictor> predictor, const RunControl& control = {});

// The keyframe trajectory against the ground truth after Sim3 alignment (the paper's), or SE3
// (no scale correction: how metric the network made the map); empty without ground truth or
// with fewer than 3 keyframes.
std::optional<eval::Evaluation> evaluateKeyframes(const RunRecord& record, const io::Trajectory* ground_truth,
                                                  eval::AlignmentKind alignment = eval::AlignmentKind::Sim3);

double mean(const std::vector<double>& values);

// Trajectory `t` as `name` of the set, in `format`.
inline void writeTrajectory(OutputSet& out, const std::string& name, const io::Trajectory& t,
                            io::TrajectoryFormat format) {
  out.write(name, [&](const std::filesystem::path& path) { io::writeTrajectory(path.string(), t, format); });
}

// Whether `folder` is the images of the folder-format dataset at `dataset`, which reads every
// image in it: a PNG written there would be a frame to the next run.
inline bool isImagesFolder(const std::filesystem::path& folder, const std::string& dataset,
                           const io::DatasetOptions& options) {
  std::error_code ec;
  return io::datasetFormat(dataset, options) == io::DatasetFormat::Folder &&
         std::filesystem::equivalent(folder, dataset, ec);
}

}  // namespace cnnsvo::apps
