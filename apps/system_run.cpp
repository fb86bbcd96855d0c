#include "system_run.hpp"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <sstream>
#include <string>
#include <thread>

#include "cnnsvo/error.hpp"

namespace cnnsvo::apps {

namespace {
io::Trajectory trajectoryOf(const std::vector<geometry::SE3>& poses, const std::vector<double>& times,
                            const std::vector<long>& indices, const std::string& source) {
  io::Trajectory t;
  t.poses = poses;
  t.times = times;
  t.frame_indices = indices;
  t.source = source;
  return t;
}

double msSince(std::chrono::steady_clock::time_point start) {
  return std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - start).count();
}

// Waits until `due_s` seconds after `start` in naps of at most 0.1 s, so that a stop (Ctrl-C)
// is seen at once however far apart the frames' times are. Returns the stop's reason, or empty
// when the time came.
std::string waitUntil(std::chrono::steady_clock::time_point start, double due_s, const RunControl& control) {
  constexpr double kNapS = 0.1;
  for (;;) {
    if (control.stop_reason) {
      std::string reason = control.stop_reason();
      if (!reason.empty()) return reason;
    }
    const double left_s = due_s - msSince(start) / 1000.0;
    if (left_s <= 0) return {};
    std::this_thread::sleep_for(std::chrono::duration<double>(std::min(left_s, kNapS)));
  }
}
}  // namespace

int RunRecord::trackingLosses() const {
  int n = 0;
  for (const auto& r : reports) n += r.result == tracking::FrameResult::Failure;
  return n;
}

io::Trajectory RunRecord::frameTrajectory() const {
  std::vector<geometry::SE3> poses;
  std::vector<long> indices;
  for (const auto& r : reports) {
    poses.push_back(r.T_world_cam);
    indices.push_back(r.frame_id);
  }
  return trajectoryOf(poses, times, indices, "cnnsvo frames");
}

io::Trajectory RunRecord::keyframeTrajectory() const {
  std::vector<geometry::SE3> poses;
  std::vector<double> kf_times;
  std::vector<long> indices;
  for (const auto& k : keyframes) {
    poses.push_back(k.T_world_cam);
    kf_times.push_back(times[size_t(k.frame)]);
    indices.push_back(k.frame);
  }
  return trajectoryOf(poses, kf_times, indices, "cnnsvo keyframes");
}

void requirePlaybackRate(double rate, const std::string& source, const std::string& field) {
  if (!std::isfinite(rate) || !(rate == 0 || rate >= kMinPlaybackRate))
    throw InputError(source, field, "0 (as fast as possible) or a factor of at least 0.001");
}

void requirePlaybackRateOption(double rate) {
  std::ostringstream text;
  text << rate;  // 1e-07, not to_string's 0.000000 beside "at least 0.001"
  requirePlaybackRate(rate, "--playback-rate", text.str());
}

namespace {
bool hasFinitePositiveDepth(const cv::Mat& depth) {
  if (depth.type() != CV_32FC1) return true;  // the reader's own checks name other types
  for (int y = 0; y < depth.rows; ++y) {
    const float* row = depth.ptr<float>(y);
    for (int x = 0; x < depth.cols; ++x)
      if (std::isfinite(row[x]) && row[x] > 0) return true;
  }
  return false;
}
}  // namespace

void requireDepthFor(depth::DepthBackend backend, const std::string& option, const std::string& folder_option,
                     const std::string& no_depth_files, const io::Dataset& dataset, const io::DatasetFrame& first) {
  const std::string name = depth::backendName(backend);
  const bool from_ground_truth =
      backend == depth::DepthBackend::Simulated || backend == depth::DepthBackend::GroundTruth;
  if (from_ground_truth && first.depth_gt.empty())
    throw InputError(dataset.name(), "depth_gt", "ground-truth depth maps (SEQ/depth_gt/) for " + option + " " + name);
  // The first map's points come from frame 0's depth: a map of NaN, zeros or infinities would
  // seed nothing, and the run would end with no pose and no word of why.
  if (from_ground_truth && !hasFinitePositiveDepth(first.depth_gt))
    throw InputError(dataset.name(), "ground-truth depth of frame 0 (SEQ/depth_gt/)",
                     "at least one finite positive depth in metres for " + option + " " + name);
  // A folder of depth maps without the first frame's names the file it looked for.
  if (backend == depth::DepthBackend::Files && first.depth.empty() && !first.depth_path.empty())
    throw InputError(first.depth_path, "depth", "the first frame's depth map for " + option + " files");
  if (backend == depth::DepthBackend::Files && first.depth.empty())
    throw InputError(dataset.name(), "depth",
                     "depth maps (SEQ/depth/ or " + folder_option + ") for " + option + " files; without them " +
                         no_depth_files);
}

RunRecord runSystem(const io::Dataset& dataset, pipeline::SystemOptions options,
                    std::unique_ptr<depth::DepthPredictor> predictor, const RunControl& control) {
  const double playback_rate = control.playback_rate;
  requirePlaybackRateOption(playback_rate);
  const auto start = std::chrono::steady_clock::now();
  RunRecord r;
  r.frames_in_dataset = dataset.size();
  double first_timestamp = 0;
  pipeline::System system(std::make_shared<geometry::PinholeCamera>(dataset.camera()), std::move(options),
                          std::move(predictor));
  // The first error ends the run (the frames before it are kept): why, in the record.
  const auto stopByError = [&r](const std::string& why) {
    if (r.stopped_by_error) return;
    r.stopped_early = why;
    r.stopped_by_error = true;
  };
  for (size_t i = 0; i < dataset.size(); ++i) {
    if (control.stop_reason) {
      r.stopped_early = control.stop_reason();
      if (!r.stopped_early.empty()) break;
    }
    io::DatasetFrame f;
    try {
      f = dataset.frame(i);
    } catch (const InputError& e) {
      stopByError(e.what());
      break;
    }
    if (playback_rate > 0) {
      if (i == 0) first_timestamp = f.timestamp;
      const double due_s = (f.timestamp - first_timestamp) / playback_rate;
      if (const double wait_s = due_s - msSince(start) / 1000.0; control.long_wait && wait_s > kLongWaitS) {
        std::ostringstream line;
        line << "frame " << i << "'s timestamp is " << f.timestamp - r.times.back() << " s after frame " << i - 1
             << "'s: waiting " << wait_s << " s at --playback-rate " << playback_rate << " (Ctrl-C stops the run)";
        control.long_wait(line.str());
      }
      r.stopped_early = waitUntil(start, due_s, control);
      if (!r.stopped_early.empty()) break;
    }
    const depth::FrameContext context{f.index, f.depth_gt, f.depth, f.image_path, f.color, f.depth_path};
    const auto frame_start = std::chrono::steady_clock::now();
    try {
      r.reports.push_back(system.addImage(f.image, f.timestamp, context));
    } catch (const std::exception& e) {
      // A depth prior the tracker waited for (a re-seeding after a loss) that failed, or the
      // mapper's error: the frames before this one are kept, as for an unreadable frame.
      stopByError(e.what());
      break;
    }
    r.track_ms.push_back(msSince(frame_start));
    r.times.push_back(f.timestamp);
    if (control.progress) control.progress(i + 1);
  }
  try {
    // A run cut short has no use for the predictions still queued (seconds each on lavapipe).
    if (!r.stopped_early.empty()) system.skipQueuedDepth();
    system.finish();
  } catch (const std::exception& e) {  // the mapper's error (its threads are stopped)
    stopByError(e.what());
  }
  r.stats = system.stats();
  // Frame ids count the images from 0, so a keyframe's id is its index in the dataset.
  // A frame whose tracking failed with an error may have joined the map as a keyframe: the
  // record holds the frames before it only.
  for (const auto& kf : mapping::keyframePoses(system.map()))
    if (size_t(kf.frame) < r.times.size()) r.keyframes.push_back(kf);
  r.points_world = mapping::mapPointPositions(system.map());
  r.wall_s = msSince(start) / 1000.0;
  return r;
}

std::optional<eval::Evaluation> evaluateKeyframes(const RunRecord& record, const io::Trajectory* ground_truth,
                                                  eval::AlignmentKind alignment) {
  if (!ground_truth || record.keyframes.size() < 3) return std::nullopt;
  eval::EvaluationOptions options;
  options.alignment = alignment;
  return eval::evaluate(record.keyframeTrajectory(), *ground_truth, options);
}

double mean(const std::vector<double>& v) {
  double sum = 0;
  for (const double x : v) sum += x;
  return v.empty() ? 0 : sum / double(v.size());
}

}  // namespace cnnsvo::apps
