#pragma once
// Disparity of the monodepth network (channel 0 of disp1, a fraction of the image width) to
// metric z-depth for the user's camera. The network was trained on KITTI stereo: for the
// training camera d_trained = baseline * f_trained / (W_trained * disp). Paper eq. 6 rescales
// by the ratio of the focal lengths, d = d_trained * f_current / f_trained, and the ratio is of
// focal lengths at one image width: the network sees every camera resized to its own input
// width, so a camera's scale is f / W, its focal length in image widths. With those,
//   d = d_trained * (f_current / W_current) / (f_trained / W_trained)
//     = baseline * f_current / (W_current * disp):
// the training camera's focal length and width cancel, and the depth of a camera does not
// change with the resolution its images come in (KITTI 00-02 at 1241 px: CNN-SVO's
// 0.3128 / disp; at half size, the same). The focal length in pixels alone would halve the
// depth of a half-size image.
#include <vector>

namespace cnnsvo::depth {

// The stereo rig the network learnt its disparities from (KITTI's colour cameras).
struct NetworkTraining {
  double baseline_m = 0.54;
};

// The camera a disparity map is converted for: focal length and width in pixels of the same
// image (only their ratio matters).
struct CameraWidthScale {
  double focal_px;
  double width_px;
};

struct DepthClamp {
  double min_m = 1e-3, max_m = 80.0;
};

// z-depth in metres for one disparity, clamped to [min_m, max_m]; zero or negative disparity
// (and +inf depth) is max_m, NaN stays NaN (no depth).
double depthFromDisparity(double disparity, const CameraWidthScale& camera,
                          const NetworkTraining& training = {}, const DepthClamp& clamp = {});

// In place over a map of disparities.
void disparityToDepth(std::vector<float>& values, const CameraWidthScale& camera,
                      const NetworkTraining& training = {}, const DepthClamp& clamp = {});

}  // namespace cnnsvo::depth
