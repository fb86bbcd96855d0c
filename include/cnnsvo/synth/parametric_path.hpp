#pragma once
// Parametric car drives for the synthetic sequences: straight, curves, stop-and-go.
// Poses are T_world_cam of a forward-looking camera (x right, y down, z forward) with
// world = the first camera, as KITTI's ground truth.
#include <string>

#include "cnnsvo/geometry/se3.hpp"

namespace cnnsvo::synth {

enum class PathKind { Straight, Curves, StopAndGo };
PathKind parsePathKind(const std::string& name);  // "straight", "curves", "stop-and-go"

struct PathOptions {
  PathKind kind = PathKind::Curves;
  int frames = 300;
  double rate_hz = 10.0;
  double speed_mps = 10.0;      // cruising speed
  double camera_height_m = 1.65;  // KITTI's camera height above the road (for a gentle bump)
};

// The camera moves along the ground plane (x-z), with heading changes for curves and speed
// profiles for stop-and-go; a small pitch oscillation gives full 6-DoF motion.
geometry::SE3Vector makeParametricPath(const PathOptions& options);

}  // namespace cnnsvo::synth
