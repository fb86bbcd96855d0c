#include "cnnsvo/tracking/keyframe_selection.hpp"

#include <cmath>

namespace cnnsvo::tracking {

bool farFromKeyframes(const geometry::SE3& T_cur_world,
                      const std::vector<geometry::Vec3>& keyframe_centres_world,
                      double median_depth, double min_distance) {
  const double d = min_distance * median_depth;
  for (const auto& centre : keyframe_centres_world) {
    const geometry::Vec3 rel = T_cur_world * centre;
    // Forward motion is allowed to go further (1.3) than sideways (1) or vertical (0.8).
    if (std::abs(rel.x()) < d && std::abs(rel.y()) < 0.8 * d && std::abs(rel.z()) < 1.3 * d)
      return false;
  }
  return true;
}

bool needNewKeyframe(const geometry::SE3& T_cur_world,
                     const std::vector<geometry::Vec3>& keyframe_centres_world,
                     double median_depth, int reprojected_matches,
                     const KeyframeSelectionOptions& options) {
  return reprojected_matches <= options.min_matches ||
         farFromKeyframes(T_cur_world, keyframe_centres_world, median_depth,
                          options.min_distance);
}

}  // namespace cnnsvo::tracking
