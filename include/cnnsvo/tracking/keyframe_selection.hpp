#pragma once
// Keyframe selection (rpg_svo FrameHandlerMono::needNewKf and CNN-SVO's frame handler): a new
// keyframe when the camera has moved far enough from every overlapping keyframe relative to the
// scene depth, or when too few map points were reprojected into the frame.
#include <vector>

#include "cnnsvo/geometry/se3.hpp"

namespace cnnsvo::tracking {

struct KeyframeSelectionOptions {
  double min_distance = 0.01;  // kfselect_mindist (CNN-SVO; SVO 1.0: 0.12), in scene depths
  int min_matches = 100;       // min_num_features_kf: at or below this, always a new keyframe
};

// SVO's distance test: false if some overlapping keyframe's centre, expressed in the current
// camera, is within (d, 0.8 d, 1.3 d) * min_distance * median scene depth on (x, y, z).
bool farFromKeyframes(const geometry::SE3& T_cur_world,
                      const std::vector<geometry::Vec3>& keyframe_centres_world,
                      double median_depth, double min_distance);

// CNN-SVO's decision: the distance test, or at most min_matches reprojected matches.
bool needNewKeyframe(const geometry::SE3& T_cur_world,
                     const std::vector<geometry::Vec3>& keyframe_centres_world,
                     double median_depth, int reprojected_matches,
                     const KeyframeSelectionOptions& options = {});

}  // namespace cnnsvo::tracking
