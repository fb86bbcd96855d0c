#include "cnnsvo/depth/disparity_to_depth.hpp"

#include <algorithm>
#include <cmath>
#include <limits>

namespace cnnsvo::depth {

double depthFromDisparity(double disparity, const CameraWidthScale& camera,
                          const NetworkTraining& training, const DepthClamp& clamp) {
  // NaN is no measurement: kept as NaN ("no depth"), never clamped into a plausible depth.
  if (std::isnan(disparity)) return std::numeric_limits<double>::quiet_NaN();
  if (disparity <= 0) return clamp.max_m;  // a sigmoid that underflowed: infinitely far
  const double depth = training.baseline_m * camera.focal_px / (camera.width_px * disparity);
  return std::clamp(depth, clamp.min_m, clamp.max_m);
}

void disparityToDepth(std::vector<float>& values, const CameraWidthScale& camera,
                      const NetworkTraining& training, const DepthClamp& clamp) {
  for (float& v : values) v = float(depthFromDisparity(v, camera, training, clamp));
}

}  // namespace cnnsvo::depth
