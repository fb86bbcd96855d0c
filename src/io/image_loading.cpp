#include "cnnsvo/io/image_loading.hpp"

#include <filesystem>

#include <opencv2/imgcodecs.hpp>

#include "cnnsvo/error.hpp"

namespace cnnsvo::io {

namespace {
std::string sizeText(int width, int height) {
  return std::to_string(width) + "x" + std::to_string(height);
}
}  // namespace

cv::Mat readImage(const std::string& path, bool color) {
  std::error_code ec;
  if (!std::filesystem::is_regular_file(path, ec))
    throw InputError(path, "image", "an existing image file");
  cv::Mat image = cv::imread(path, color ? cv::IMREAD_COLOR : cv::IMREAD_GRAYSCALE);
  if (image.empty())
    throw InputError(path, "image", "an image OpenCV can decode (png, jpg, pgm), file is corrupt");
  return image;
}

cv::Mat fitImageToCamera(const cv::Mat& image, const geometry::PinholeCamera& camera,
                         const std::string& path) {
  const int w = camera.width(), h = camera.height();
  if (image.cols == w && image.rows == h) return image;
  if (image.cols > w && image.rows == h) return image(cv::Rect(0, 0, w, h)).clone();
  throw InputError(path, "image size",
                   sizeText(w, h) + " (camera size) or wider with the same height (cropped on "
                   "the right), found " + sizeText(image.cols, image.rows));
}

}  // namespace cnnsvo::io
