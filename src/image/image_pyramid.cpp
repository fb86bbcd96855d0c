#include "cnnsvo/image/image_pyramid.hpp"

#include <stdexcept>
#include <string>

namespace cnnsvo::image {

cv::Mat halfSample(const cv::Mat& in) {
  cv::Mat out(in.rows / 2, in.cols / 2, CV_8UC1);
  for (int y = 0; y < out.rows; ++y) {
    const uchar* top = in.ptr<uchar>(2 * y);
    const uchar* bottom = in.ptr<uchar>(2 * y + 1);
    uchar* dst = out.ptr<uchar>(y);
    for (int x = 0; x < out.cols; ++x)
      dst[x] = uchar((top[2 * x] + top[2 * x + 1] + bottom[2 * x] + bottom[2 * x + 1]) / 4);
  }
  return out;
}

ImagePyramid buildPyramid(const cv::Mat& image, int n_levels) {
  if (image.type() != CV_8UC1)
    throw std::invalid_argument("image pyramid: expected an 8-bit grey image (CV_8UC1)");
  if (n_levels < 1 || (image.cols >> (n_levels - 1)) < 1 || (image.rows >> (n_levels - 1)) < 1)
    throw std::invalid_argument("image pyramid: " + std::to_string(image.cols) + "x" +
                                std::to_string(image.rows) + " is too small for " +
                                std::to_string(n_levels) + " levels");
  ImagePyramid p;
  p.levels.reserve(size_t(n_levels));
  p.levels.push_back(image);
  for (int l = 1; l < n_levels; ++l) p.levels.push_back(halfSample(p.levels.back()));
  return p;
}

}  // namespace cnnsvo::image
