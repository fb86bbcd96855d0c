#pragma once
// Image reading with the size rule of the original: an image wider than the camera is cropped
// on the right to the camera width (KITTI 1241/1226 px -> 1232/1216); any other mismatch is an
// error naming the file.
#include <string>

#include <opencv2/core.hpp>

#include "cnnsvo/geometry/pinhole_camera.hpp"

namespace cnnsvo::io {

// The largest image side read: a camera image is far smaller (KITTI 1241x376, RobotCar
// 1280x960); an image of 30000x30000 once took cnnsvo-depth 13.5 GB. A PNG, JPEG, PNM or BMP is
// refused from its header (image_header.hpp); another format (TIFF, WebP) only once decoded.
constexpr int kMaxImageSide = 8192;

// Decodes an image file with OpenCV's imread `flags`. Throws InputError(path, field, ...) for a
// missing file, a truncated PNG (found by walking its chunks to IEND first, so that libpng does
// not print its own error line), an image with a side over kMaxImageSide (from its header,
// before decoding, where imageHeaderSize reads it) or anything OpenCV cannot decode.
cv::Mat decodeImageFile(const std::string& path, int flags, const std::string& field = "image");

// Reads an image (cv::IMREAD_UNCHANGED semantics are not used: `color` selects BGR or grey).
// Throws InputError for a missing or undecodable file.
cv::Mat readImage(const std::string& path, bool color);

// Encodes `image` as PNG and writes the whole of it to `path`, or throws InputError(path, what,
// ...): the file is closed and checked before this returns, so a full disk cannot leave a
// truncated PNG that passes for a complete one (cv::imwrite does not check its close). A new or
// regular file is replaced only by a complete one (written beside it, then renamed).
void writePng(const std::string& path, const cv::Mat& image, const std::string& what = "PNG");

// Crops on the right when wider; throws InputError(path, "image size", ...) otherwise.
cv::Mat fitImageToCamera(const cv::Mat& image, const geometry::PinholeCamera& camera,
                         const std::string& path);

}  // namespace cnnsvo::io
