#include "cnnsvo/mapping/vo_run.hpp"

#include <algorithm>

namespace cnnsvo::mapping {

std::vector<KeyframePose> keyframePoses(const map::Map& map) {
  std::vector<KeyframePose> poses;
  for (const auto& kf : map.retiredKeyframes()) poses.push_back({kf.id, kf.T_world_cam});
  for (const auto& kf : map.keyframes()) poses.push_back({kf->id(), kf->T_world_cam()});
  std::sort(poses.begin(), poses.end(), [](const KeyframePose& a, const KeyframePose& b) { return a.frame < b.frame; });
  return poses;
}

std::vector<geometry::Vec3> mapPointPositions(const map::Map& map) {
  std::vector<geometry::Vec3> positions = map.retiredPoints();
  for (const auto& p : map.points()) positions.push_back(p->position_world);
  return positions;
}

VoRun runMonocularVo(std::shared_ptr<const geometry::PinholeCamera> camera,
                     const config::VoParameters& parameters, PriorKind prior,
                     const tracking::SequenceAccess& sequence,
                     const std::function<void(const tracking::TrackedFrame&)>& progress) {
  tracking::RecentDepth depth;
  tracking::FrameHandlerOptions options;
  options.parameters = parameters;
  tracking::FrameHandler handler(camera, options, [&](const map::Frame& f) { return depth.get(f.id()); });
  Mapper mapper(handler.map(), mapperOptions(parameters, prior));
  handler.on_keyframe = [&](const std::shared_ptr<map::Frame>& kf) {
    mapper.addKeyframe(kf, prior == PriorKind::Cnn ? depth.get(kf->id()) : cv::Mat());
  };
  handler.on_frame = [&](const std::shared_ptr<map::Frame>& f) { mapper.addFrame(f); };

  VoRun run;
  run.tracking = tracking::runSequence(handler, sequence, depth, progress);
  run.mapping = mapper.stats();
  run.keyframes = keyframePoses(handler.map());
  for (const auto& p : handler.map().points()) run.points_world.push_back(p->position_world);
  run.map_points = int(run.points_world.size());
  return run;
}

}  // namespace cnnsvo::mapping
