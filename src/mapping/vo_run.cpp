#include "cnnsvo/mapping/vo_run.hpp"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <map>
#include <optional>

namespace cnnsvo::mapping {

VoRun runMonocularVo(std::shared_ptr<const geometry::PinholeCamera> camera,
                     const config::VoParameters& parameters, PriorKind prior,
                     const tracking::SequenceAccess& sequence,
                     const std::function<void(const tracking::TrackedFrame&)>& progress) {
  std::map<int, cv::Mat> depth_by_frame;  // this frame's and the last one's (relocalisation)
  const auto depthOf = [&](int id) {
    const auto it = depth_by_frame.find(id);
    return it == depth_by_frame.end() ? cv::Mat() : it->second;
  };
  tracking::FrameHandlerOptions options;
  options.parameters = parameters;
  tracking::FrameHandler handler(camera, options, [&](const map::Frame& f) { return depthOf(f.id()); });
  Mapper mapper(handler.map(), mapperOptions(parameters, prior));
  handler.on_keyframe = [&](const std::shared_ptr<map::Frame>& kf) {
    mapper.addKeyframe(kf, prior == PriorKind::Cnn ? depthOf(kf->id()) : cv::Mat());
  };
  handler.on_frame = [&](const std::shared_ptr<map::Frame>& f) { mapper.addFrame(f); };

  VoRun run;
  std::optional<geometry::SE3> first_true, last_true;
  for (int i = 0; i < sequence.count; ++i) {
    cv::Mat image, depth;
    geometry::SE3 T_true;
    sequence.read(i, image, depth, T_true);
    if (!sequence.has_truth) T_true = geometry::SE3();
    if (!first_true) first_true = T_true;
    const geometry::SE3 T_true_rel = first_true->inverse() * T_true;
    if (last_true) run.tracking.path_length_m += (last_true->translation() - T_true_rel.translation()).norm();
    last_true = T_true_rel;
    depth_by_frame[i] = depth;
    depth_by_frame.erase(i - 2);

    tracking::TrackedFrame t;
    const auto t0 = std::chrono::steady_clock::now();
    t.report = handler.addImage(image, double(i));
    t.ms = std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();
    t.T_world_cam_true = T_true_rel;
    if (sequence.has_truth) {
      t.translation_error_m = (t.report.T_world_cam.translation() - T_true_rel.translation()).norm();
      t.rotation_error_deg =
          (T_true_rel.inverse() * t.report.T_world_cam).rotation().angle() * 180.0 / M_PI;
    }
    run.tracking.keyframes += t.report.result == tracking::FrameResult::Keyframe;
    if (t.report.result == tracking::FrameResult::Failure)
      ++run.tracking.failures;
    else
      run.tracking.max_translation_error_m = std::max(run.tracking.max_translation_error_m, t.translation_error_m);
    run.tracking.frames.push_back(t);
    if (progress) progress(run.tracking.frames.back());
  }
  run.mapping = mapper.stats();
  for (const auto& kf : handler.map().keyframes()) run.keyframes.push_back({kf->id(), kf->T_world_cam()});
  std::sort(run.keyframes.begin(), run.keyframes.end(),
            [](const KeyframePose& a, const KeyframePose& b) { return a.frame < b.frame; });
  for (const auto& p : handler.map().points()) run.points_world.push_back(p->position_world);
  run.map_points = int(run.points_world.size());
  return run;
}

}  // namespace cnnsvo::mapping
