#include "cnnsvo/image/feature_detection.hpp"

#include <algorithm>
#include <cmath>
#include <opencv2/features2d.hpp>
#include <stdexcept>

namespace cnnsvo::image {

namespace {
// Checked before the grid's members are computed from it (a zero cell size divides by zero).
int checkedCellSize(int width, int height, int cell_size) {
  if (cell_size < 1 || width < 1 || height < 1)
    throw std::invalid_argument("feature grid: positive sizes expected");
  return cell_size;
}
}  // namespace

FeatureGrid::FeatureGrid(int width, int height, int cell_size)
    : cell_size_(checkedCellSize(width, height, cell_size)),
      cols_((width + cell_size_ - 1) / cell_size_),
      rows_((height + cell_size_ - 1) / cell_size_),
      occupied_(size_t(cols_) * size_t(rows_), false) {}

int FeatureGrid::cellOf(const geometry::Vec2& px) const {
  const int cx = std::clamp(int(px.x() / cell_size_), 0, cols_ - 1);
  const int cy = std::clamp(int(px.y() / cell_size_), 0, rows_ - 1);
  return cy * cols_ + cx;
}

double shiTomasiScore(const cv::Mat& img, int u, int v) {
  constexpr int kHalf = 4, kBox = 2 * kHalf;
  const int x_min = u - kHalf, y_min = v - kHalf;
  // Central differences reach one pixel beyond the box on each side.
  if (x_min < 1 || u + kHalf >= img.cols - 1 || y_min < 1 || v + kHalf >= img.rows - 1) return 0.0;
  double xx = 0, yy = 0, xy = 0;
  for (int y = y_min; y < y_min + kBox; ++y) {
    const uchar* row = img.ptr<uchar>(y);
    const uchar* above = img.ptr<uchar>(y - 1);
    const uchar* below = img.ptr<uchar>(y + 1);
    for (int x = x_min; x < x_min + kBox; ++x) {
      const double dx = double(row[x + 1]) - row[x - 1];
      const double dy = double(below[x]) - above[x];
      xx += dx * dx;
      yy += dy * dy;
      xy += dx * dy;
    }
  }
  const double norm = 2.0 * kBox * kBox;
  xx /= norm;
  yy /= norm;
  xy /= norm;
  return 0.5 * (xx + yy - std::sqrt((xx + yy) * (xx + yy) - 4.0 * (xx * yy - xy * xy)));
}

std::vector<Corner> levelCorners(const cv::Mat& level_image, int level, int fast_threshold) {
  std::vector<cv::KeyPoint> keypoints;
  cv::FAST(level_image, keypoints, fast_threshold, true, cv::FastFeatureDetector::TYPE_9_16);
  std::vector<Corner> corners;
  corners.reserve(keypoints.size());
  for (const auto& kp : keypoints) {
    const int u = int(std::lround(kp.pt.x)), v = int(std::lround(kp.pt.y));
    corners.push_back({baseFromLevel(geometry::Vec2(u, v), level), level,
                       shiTomasiScore(level_image, u, v)});
  }
  return corners;
}

std::vector<Corner> detectFeatures(const ImagePyramid& pyramid, const DetectorOptions& o,
                                   const FeatureGrid& occupied) {
  const int n_cells = occupied.cols() * occupied.rows();
  std::vector<Corner> best(static_cast<size_t>(n_cells));
  std::vector<bool> has(static_cast<size_t>(n_cells), false);
  const int levels = std::min(o.levels, pyramid.size());
  for (int l = 0; l < levels; ++l)
    for (const Corner& c : levelCorners(pyramid[l], l, o.fast_threshold)) {
      const int cell = occupied.cellOf(c.px);
      if (occupied.occupied(cell)) continue;
      if (!has[size_t(cell)] || c.score > best[size_t(cell)].score) {
        best[size_t(cell)] = c;
        has[size_t(cell)] = true;
      }
    }
  std::vector<Corner> features;
  for (int cell = 0; cell < n_cells; ++cell)
    if (has[size_t(cell)] && best[size_t(cell)].score > o.min_score)
      features.push_back(best[size_t(cell)]);
  if (int(features.size()) > o.max_features) {
    // Keep the strongest (stable: equal scores keep the cell order), then restore cell order.
    std::stable_sort(features.begin(), features.end(),
                     [](const Corner& a, const Corner& b) { return a.score > b.score; });
    features.resize(size_t(o.max_features));
    std::sort(features.begin(), features.end(), [&](const Corner& a, const Corner& b) {
      return occupied.cellOf(a.px) < occupied.cellOf(b.px);
    });
  }
  return features;
}

}  // namespace cnnsvo::image
