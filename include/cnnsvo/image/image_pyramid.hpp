#pragma once
// Image pyramid of 8-bit grey images by 2x2 box half-sampling (rpg_vikit halfSample: the mean
// of each 2x2 block, truncated), and bilinear sampling of intensities and gradients.
#include <vector>

#include <opencv2/core.hpp>

namespace cnnsvo::image {

// Half-size image (floor(w / 2) x floor(h / 2)): each pixel is (a + b + c + d) / 4, truncated.
cv::Mat halfSample(const cv::Mat& image);

struct ImagePyramid {
  std::vector<cv::Mat> levels;  // levels[0] is the input; level L is half of level L - 1
  int size() const { return int(levels.size()); }
  const cv::Mat& operator[](int level) const { return levels[size_t(level)]; }
};

// `n_levels` >= 1 levels of a CV_8UC1 image; throws std::invalid_argument for another type or
// an image too small for the levels asked (every level at least 1x1).
ImagePyramid buildPyramid(const cv::Mat& image, int n_levels);

// Pixel coordinates between levels. A level-L pixel averages a 2^L x 2^L block of level-0
// pixels, so its centre lies at level-0 coordinate (x_L + 0.5) 2^L - 0.5, not at x_L 2^L
// (rpg_svo's shortcut, off by up to half a level-0 pixel per level).
inline double levelFromBase(double x0, int level) {
  return (x0 + 0.5) / double(1 << level) - 0.5;
}
inline double baseFromLevel(double x_level, int level) {
  return (x_level + 0.5) * double(1 << level) - 0.5;
}
template <typename Vec>
Vec levelFromBase(const Vec& p0, int level) {
  return Vec(levelFromBase(p0.x(), level), levelFromBase(p0.y(), level));
}
template <typename Vec>
Vec baseFromLevel(const Vec& p, int level) {
  return Vec(baseFromLevel(p.x(), level), baseFromLevel(p.y(), level));
}

// Bilinear intensity at (x, y) in pixel coordinates (pixel centres at integers). The caller
// keeps (x, y) inside [0, w - 1) x [0, h - 1).
inline float interpolate(const cv::Mat& image, double x, double y) {
  const int x0 = int(x), y0 = int(y);
  const float ax = float(x - x0), ay = float(y - y0);
  const uchar* row0 = image.ptr<uchar>(y0) + x0;
  const uchar* row1 = image.ptr<uchar>(y0 + 1) + x0;
  return (1 - ay) * ((1 - ax) * row0[0] + ax * row0[1]) + ay * ((1 - ax) * row1[0] + ax * row1[1]);
}

// Bilinear samples on the grid (x0 + i, y0 + j), 0 <= i < w, 0 <= j < h, into out[j * w + i]:
// interpolate's values with its four weights computed once for the grid (every sample of a
// patch at integer offsets has the same fractional position). The caller keeps the grid inside
// [0, w - 1) x [0, h - 1) as for interpolate.
inline void interpolateGrid(const cv::Mat& image, double x0, double y0, int w, int h, float* out) {
  const int ix = int(x0), iy = int(y0);
  const float ax = float(x0 - ix), ay = float(y0 - iy);
  const float w00 = (1 - ay) * (1 - ax), w01 = (1 - ay) * ax, w10 = ay * (1 - ax), w11 = ay * ax;
  for (int j = 0; j < h; ++j) {
    const uchar* row0 = image.ptr<uchar>(iy + j) + ix;
    const uchar* row1 = image.ptr<uchar>(iy + j + 1) + ix;
    for (int i = 0; i < w; ++i)
      out[j * w + i] = w00 * row0[i] + w01 * row0[i + 1] + w10 * row1[i] + w11 * row1[i + 1];
  }
}

// Bicubic intensity (Keys' cubic convolution, a = -0.5) at (x, y). Unlike bilinear sampling it
// does not blur between pixel centres, so sub-pixel alignment is not biased towards them. The
// caller keeps (x, y) inside [1, w - 2) x [1, h - 2): canInterpolate(image, x, y, 1).
float interpolateCubic(const cv::Mat& image, double x, double y);

// Bicubic samples on the grid (x0 + i, y0 + j), 0 <= i < w <= 16, 0 <= j < h <= 16, into
// out[j * w + i]: interpolateCubic's values (up to the rounding of x0 + i), with the weights
// computed once for the whole grid and the filter applied separably, about 4x fewer operations
// for an 8x8 patch. The caller keeps the grid inside [1, w - 2) x [1, h - 2) as above.
void interpolateCubicGrid(const cv::Mat& image, double x0, double y0, int w, int h, float* out);

// Whether bilinear sampling at (x, y) stays inside the image with `border` pixels to spare.
inline bool canInterpolate(const cv::Mat& image, double x, double y, int border = 0) {
  return x >= border && y >= border && x < image.cols - 1 - border && y < image.rows - 1 - border;
}

}  // namespace cnnsvo::image
