#include "cnnsvo/tracking/tracking_only.hpp"

#include <chrono>
#include <cmath>
#include <optional>

namespace cnnsvo::tracking {

TrackingRun runSequence(FrameHandler& handler, const SequenceAccess& sequence, RecentDepth& depth,
                        const std::function<void(const TrackedFrame&)>& progress) {
  TrackingRun run;
  std::optional<geometry::SE3> first_true, last_true;
  for (int i = 0; i < sequence.count; ++i) {
    cv::Mat image, frame_depth;
    geometry::SE3 T_true;
    sequence.read(i, image, frame_depth, T_true);
    if (!sequence.has_truth) T_true = geometry::SE3();
    if (!first_true) first_true = T_true;
    const geometry::SE3 T_true_rel = first_true->inverse() * T_true;
    if (last_true) run.path_length_m += (last_true->translation() - T_true_rel.translation()).norm();
    last_true = T_true_rel;
    depth.put(i, frame_depth);

    TrackedFrame t;
    const auto t0 = std::chrono::steady_clock::now();
    t.report = handler.addImage(image, double(i));
    t.ms = std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();
    t.T_world_cam_true = T_true_rel;
    if (sequence.has_truth) {
      t.translation_error_m = (t.report.T_world_cam.translation() - T_true_rel.translation()).norm();
      t.rotation_error_deg =
          (T_true_rel.inverse() * t.report.T_world_cam).rotation().angle() * 180.0 / M_PI;
    }
    run.keyframes += t.report.result == FrameResult::Keyframe;
    if (t.report.result == FrameResult::Failure)
      ++run.failures;
    else
      run.max_translation_error_m = std::max(run.max_translation_error_m, t.translation_error_m);
    run.frames.push_back(t);
    if (progress) progress(run.frames.back());
  }
  return run;
}

TrackingRun runTrackingOnly(std::shared_ptr<const geometry::PinholeCamera> camera,
                            const config::VoParameters& parameters, const SequenceAccess& sequence,
                            const std::function<void(const TrackedFrame&)>& progress) {
  RecentDepth depth;
  FrameHandlerOptions options;
  options.parameters = parameters;
  options.tracking_only = true;
  FrameHandler handler(camera, options, [&](const map::Frame& f) { return depth.get(f.id()); });
  return runSequence(handler, sequence, depth, progress);
}

}  // namespace cnnsvo::tracking
