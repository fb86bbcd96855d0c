#pragma once
// Disparity of the monodepth network (channel 0 of disp1, a fraction of the image width) to
// metric z-depth for the user's camera. The network was trained on KITTI 00-02 stereo:
// d_trained = baseline * f_trained / (W_trained * disp); paper eq. 6 rescales to the current
// focal length, d = d_trained * f_current / f_trained. Together one formula,
// d = baseline * f_current / (W_trained * disp): the focal ratio is applied once.
#include <vector>

namespace cnnsvo::depth {

struct TrainingCamera {
  double baseline_m = 0.54;
  double focal_px = 718.856;
  double width_px = 1241;
};

struct DepthClamp {
  double min_m = 1e-3, max_m = 80.0;
};

// z-depth in metres for one disparity, clamped to [min_m, max_m]; zero or negative disparity
// (and +inf depth) is max_m, NaN stays NaN (no depth).
double depthFromDisparity(double disparity, double focal_current_px,
                          const TrainingCamera& trained = {}, const DepthClamp& clamp = {});

// In place over a map of disparities.
void disparityToDepth(std::vector<float>& values, double focal_current_px,
                      const TrainingCamera& trained = {}, const DepthClamp& clamp = {});

}  // namespace cnnsvo::depth
