#pragma once
// Image reading with the size rule of the original: an image wider than the camera is cropped
// on the right to the camera width (KITTI 1241/1226 px -> 1232/1216); any other mismatch is an
// error naming the file.
#include <string>

#include <opencv2/core.hpp>

#include "cnnsvo/geometry/pinhole_camera.hpp"

namespace cnnsvo::io {

// Reads an image (cv::IMREAD_UNCHANGED semantics are not used: `color` selects BGR or grey).
// Throws InputError for a missing or undecodable file.
cv::Mat readImage(const std::string& path, bool color);

// Crops on the right when wider; throws InputError(path, "image size", ...) otherwise.
cv::Mat fitImageToCamera(const cv::Mat& image, const geometry::PinholeCamera& camera,
                         const std::string& path);

}  // namespace cnnsvo::io
