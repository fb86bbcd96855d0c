#include "cnnsvo/tracking/tracking_only.hpp"

#include <chrono>
#include <cmath>
#include <map>
#include <optional>

namespace cnnsvo::tracking {

TrackingRun runTrackingOnly(std::shared_ptr<const geometry::PinholeCamera> camera,
                            const config::VoParameters& parameters, const SequenceAccess& sequence,
                            const std::function<void(const TrackedFrame&)>& progress) {
  // The depth of the frame being processed; the handler asks for the last frame's depth when
  // it recovers, so the previous one is kept too.
  std::map<int, cv::Mat> depth_by_frame;
  FrameHandlerOptions options;
  options.parameters = parameters;
  options.tracking_only = true;
  FrameHandler handler(camera, options, [&](const map::Frame& f) {
    const auto it = depth_by_frame.find(f.id());
    return it == depth_by_frame.end() ? cv::Mat() : it->second;
  });

  TrackingRun run;
  std::optional<geometry::SE3> first_true, last_true;
  for (int i = 0; i < sequence.count; ++i) {
    cv::Mat image, depth;
    geometry::SE3 T_true;
    sequence.read(i, image, depth, T_true);
    if (!first_true) first_true = T_true;
    // Ground truth re-expressed with the first camera as the world, as the estimate is.
    const geometry::SE3 T_true_rel = first_true->inverse() * T_true;
    if (last_true) run.path_length_m += (last_true->translation() - T_true_rel.translation()).norm();
    last_true = T_true_rel;

    depth_by_frame[i] = depth;  // frame ids are the sequence indices
    depth_by_frame.erase(i - 2);
    TrackedFrame t;
    const auto t0 = std::chrono::steady_clock::now();
    t.report = handler.addImage(image, double(i));
    t.ms = std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();
    t.T_world_cam_true = T_true_rel;
    const geometry::SE3 d = t.T_world_cam_true.inverse() * t.report.T_world_cam;
    t.translation_error_m = (t.report.T_world_cam.translation() - T_true_rel.translation()).norm();
    t.rotation_error_deg = d.rotation().angle() * 180.0 / M_PI;
    run.keyframes += t.report.result == FrameResult::Keyframe;
    if (t.report.result == FrameResult::Failure) {
      ++run.failures;
    } else {
      run.max_translation_error_m = std::max(run.max_translation_error_m, t.translation_error_m);
    }
    run.frames.push_back(t);
    if (progress) progress(run.frames.back());
  }
  return run;
}

}  // namespace cnnsvo::tracking
