#pragma once
// A synchronous monocular VO run over a sequence: the frame handler tracks every frame, the
// mapper seeds every keyframe from its depth prior and updates the seeds with every frame, in
// order on one thread (the system issue runs the same stages on their threads). The sequence's
// depth is the prior: the simulated or real network's, or ground truth.
#include "cnnsvo/mapping/mapper.hpp"
#include "cnnsvo/tracking/tracking_only.hpp"

namespace cnnsvo::mapping {

struct KeyframePose {
  int frame = 0;          // index in the sequence
  geometry::SE3 T_world_cam;
};

// Every keyframe of a run, by frame: those the map removed at their poses as they left it, and
// the map's own at their current ones. (The map's keyframes alone, once all there was, leave a
// bounded map's trajectory its last max_n_kfs keyframes: a second of driving.)
std::vector<KeyframePose> keyframePoses(const map::Map& map);

// Every map point of a run: those that left with their keyframes (where they were then), then
// the map's own (map.ply; the map's alone are a bounded map's last 100 keyframes' points).
std::vector<geometry::Vec3> mapPointPositions(const map::Map& map);

struct VoRun {
  tracking::TrackingRun tracking;
  MapperStats mapping;
  int map_points = 0;
  std::vector<KeyframePose> keyframes;           // every keyframe (keyframePoses) at the end
  std::vector<geometry::Vec3> points_world;      // the map's points at the end
};

VoRun runMonocularVo(std::shared_ptr<const geometry::PinholeCamera> camera,
                     const config::VoParameters& parameters, PriorKind prior,
                     const tracking::SequenceAccess& sequence,
                     const std::function<void(const tracking::TrackedFrame&)>& progress = {});

}  // namespace cnnsvo::mapping
