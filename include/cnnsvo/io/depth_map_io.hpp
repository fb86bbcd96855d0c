#pragma once
// Per-frame depth maps, compatible with the original's offline mode:
//   DIR/depth_<i>.npy : float32 or float64, 2-D C order, z-depth in metres; non-finite or 0 = none
//   DIR/%06d.png      : uint16, value / 256 m, 0 = none
// i is the 0-based frame number without zero padding. Loaded maps are CV_32FC1 with NaN where
// there is no depth, and must have the camera's size (wider maps are cropped like images).
#include <optional>
#include <string>

#include <opencv2/core.hpp>

#include "cnnsvo/geometry/pinhole_camera.hpp"

namespace cnnsvo::io {

// Reads a .npy file (float32/float64, little endian, 2-D). Throws InputError on anything else.
cv::Mat readNpy(const std::string& path);
// Writes a CV_32FC1 map as float32 .npy.
void writeNpy(const std::string& path, const cv::Mat& depth);

// What a depth map is read for. Ground truth may be empty where a sensor saw nothing; a depth
// prior without a single valid pixel is a broken depth source (it could not seed one point), so
// reading one is an error rather than a run that never initializes.
enum class DepthMapRole { Prior, GroundTruth };

// The files readDepthMap looks for, as a message names them: "DIR/depth_N.npy (or DIR/NNNNNN.png)".
std::string depthMapNames(const std::string& dir, int frame_number);

// The depth map of frame `frame_number` in `dir` (npy first, then png); nullopt if neither file
// exists; throws InputError for a corrupt file, a wrong size, or a prior without valid depth.
std::optional<cv::Mat> readDepthMap(const std::string& dir, int frame_number,
                                    const geometry::PinholeCamera& camera,
                                    DepthMapRole role = DepthMapRole::GroundTruth);

}  // namespace cnnsvo::io
