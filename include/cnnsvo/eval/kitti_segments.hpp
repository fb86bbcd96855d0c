#pragma once
// The KITTI odometry devkit's segment errors (translation %, rotation deg/100 m over
// 100..800 m), computed after the chosen alignment (Sim3 for monocular estimates).
#include <limits>
#include <vector>

#include "cnnsvo/eval/metrics.hpp"

namespace cnnsvo::eval {

struct SegmentLengthError {
  double length = 0;             // metres
  size_t count = 0;
  double translation_percent = 0;
  double rotation_deg_per_100m = 0;
};

struct KittiSegmentResult {
  size_t count = 0;
  // The reference's segments, estimated at both ends or not: a keyframe trajectory is judged on
  // the segments that start and end at keyframes, count of possible.
  size_t possible = 0;
  // NaN (JSON null) without a segment: a trajectory shorter than 100 m has no score, not 0 %.
  double translation_percent = std::numeric_limits<double>::quiet_NaN();  // mean of t_err / length * 100
  double rotation_deg_per_100m = std::numeric_limits<double>::quiet_NaN();  // mean of r_err / length, deg / 100 m
  std::vector<SegmentLengthError> per_length;  // lengths with at least one segment
};

// KITTI devkit / kitti-odom-eval segments (100..800 m) on the full reference: start frames every
// 10 reference poses, the end frame the first one more than `length` metres further along the
// reference path; a segment counts when both ends have an aligned estimate pose. Error
// inv(inv(P_a) P_b) inv(Q_a) Q_b in general 4x4 inverses; rotation error acos((trace - 1) / 2),
// translation error its translation norm, both per metre (double precision, as kitti-odom-eval).
KittiSegmentResult kittiSegmentErrors(const AlignedPair& pair, const io::Trajectory& ref);

}  // namespace cnnsvo::eval
