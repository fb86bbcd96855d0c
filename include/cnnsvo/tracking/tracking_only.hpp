#pragma once
// Tracking-only runs: the frame handler on a sequence whose depth is known exactly (the
// synthetic drive's depth_gt), with keyframe points taken from that depth instead of the depth
// filter, so the front end is judged alone. Used by the tests and cnnsvo-bench-tracking.
#include <functional>
#include <map>
#include <vector>

#include "cnnsvo/tracking/frame_handler.hpp"

namespace cnnsvo::tracking {

struct TrackedFrame {
  FrameReport report;
  geometry::SE3 T_world_cam_true;
  double ms = 0;                    // wall time of addImage
  double translation_error_m = 0;   // |t_est - t_true| (world = first camera, metric depth)
  double rotation_error_deg = 0;
};

struct TrackingRun {
  std::vector<TrackedFrame> frames;
  int keyframes = 0, failures = 0;
  double path_length_m = 0;
  double max_translation_error_m = 0;  // over tracked frames
};

// A source of frames: image, exact depth and true pose of frame i (0..count-1).
struct SequenceAccess {
  int count = 0;
  std::function<void(int i, cv::Mat& image, cv::Mat& depth, geometry::SE3& T_world_cam)> read;
  // Without ground truth the poses read are ignored and the error figures stay 0.
  bool has_truth = true;
};

// The depth maps of the frame being processed and the one before it (the handler asks for the
// last frame's when it re-seeds after a loss): what a run's DepthSource reads.
class RecentDepth {
 public:
  void put(int frame, const cv::Mat& depth) {
    maps_[frame] = depth;
    maps_.erase(frame - 2);
  }
  cv::Mat get(int frame) const {
    const auto it = maps_.find(frame);
    return it == maps_.end() ? cv::Mat() : it->second;
  }

 private:
  std::map<int, cv::Mat> maps_;
};

// Runs every frame of `sequence` through `handler` (whose frame ids are the sequence indices),
// storing each frame's depth in `depth` first, and judges the poses against the ground truth
// (re-expressed with the first camera as the world, as the estimate is).
TrackingRun runSequence(FrameHandler& handler, const SequenceAccess& sequence, RecentDepth& depth,
                        const std::function<void(const TrackedFrame&)>& progress = {});

// Runs every frame through a tracking-only FrameHandler; `progress` (may be empty) is called
// after each frame.
TrackingRun runTrackingOnly(std::shared_ptr<const geometry::PinholeCamera> camera,
                            const config::VoParameters& parameters, const SequenceAccess& sequence,
                            const std::function<void(const TrackedFrame&)>& progress = {});

}  // namespace cnnsvo::tracking
