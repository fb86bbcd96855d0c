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

namespace {
// Keys' cubic convolution weights for the four taps at offsets -1, 0, 1, 2 from floor(x).
void cubicWeights(double t, double w[4]) {
  constexpr double a = -0.5;
  const auto near = [](double d) { return ((a + 2) * d - (a + 3)) * d * d + 1; };    // |d| <= 1
  const auto far = [](double d) { return ((a * d - 5 * a) * d + 8 * a) * d - 4 * a; };  // 1 < |d| < 2
  w[0] = far(1 + t);
  w[1] = near(t);
  w[2] = near(1 - t);
  w[3] = far(2 - t);
}
}  // namespace

float interpolateCubic(const cv::Mat& image, double x, double y) {
  const int x0 = int(x), y0 = int(y);
  double wx[4], wy[4];
  cubicWeights(x - x0, wx);
  cubicWeights(y - y0, wy);
  double sum = 0;
  for (int j = 0; j < 4; ++j) {
    const uchar* row = image.ptr<uchar>(y0 - 1 + j) + (x0 - 1);
    sum += wy[j] * (wx[0] * row[0] + wx[1] * row[1] + wx[2] * row[2] + wx[3] * row[3]);
  }
  return float(sum);
}

void interpolateCubicGrid(const cv::Mat& image, double x0, double y0, int w, int h, float* out) {
  constexpr int kMax = 16;
  if (w < 1 || h < 1 || w > kMax || h > kMax)
    throw std::invalid_argument("interpolateCubicGrid: grid of " + std::to_string(w) + "x" +
                                std::to_string(h) + " (at most 16x16)");
  const int xi = int(x0), yi = int(y0);
  double wx[4], wy[4];
  cubicWeights(x0 - xi, wx);
  cubicWeights(y0 - yi, wy);
  // Horizontal pass over the h + 3 rows the vertical taps reach, then the vertical pass, in the
  // order interpolateCubic sums.
  double horizontal[kMax + 3][kMax];
  for (int r = 0; r < h + 3; ++r) {
    const uchar* row = image.ptr<uchar>(yi - 1 + r) + (xi - 1);
    for (int i = 0; i < w; ++i)
      horizontal[r][i] = wx[0] * row[i] + wx[1] * row[i + 1] + wx[2] * row[i + 2] + wx[3] * row[i + 3];
  }
  for (int j = 0; j < h; ++j)
    for (int i = 0; i < w; ++i) {
      double sum = 0;
      for (int k = 0; k < 4; ++k) sum += wy[k] * horizontal[j + k][i];
      out[j * w + i] = float(sum);
    }
}

}  // namespace cnnsvo::image
