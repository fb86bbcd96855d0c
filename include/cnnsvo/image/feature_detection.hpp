#pragma once
// SVO's feature detector: FAST corners on every pyramid level, bucketed into a grid of square
// cells; in each free cell the corner with the highest Shi-Tomasi score wins, and winners above
// the score threshold become features (rpg_svo feature_detection.cpp, CNN-SVO parameters).
#include <vector>

#include "cnnsvo/geometry/so3.hpp"
#include "cnnsvo/image/image_pyramid.hpp"

namespace cnnsvo::image {

struct DetectorOptions {
  int cell_size = 30;           // grid_size [px at level 0]
  int levels = 4;               // n_pyr_levels: levels searched for corners
  int fast_threshold = 20;      // FAST intensity threshold
  double min_score = 30;        // triang_min_corner_score (Shi-Tomasi); SVO 1.0: 20
  int max_features = 200;       // max_fts: the best-scoring winners are kept
};

struct Corner {
  geometry::Vec2 px;  // level-0 pixel coordinates
  int level = 0;
  double score = 0;   // Shi-Tomasi
};

// Which cells already hold a feature (existing features, matched seeds): those are skipped.
class FeatureGrid {
 public:
  FeatureGrid(int width, int height, int cell_size);
  int cols() const { return cols_; }
  int rows() const { return rows_; }
  int cellSize() const { return cell_size_; }
  // Cell of a level-0 pixel: floor(y / cell) * cols + floor(x / cell).
  int cellOf(const geometry::Vec2& px) const;
  bool occupied(int cell) const { return occupied_[size_t(cell)]; }
  void occupy(int cell) { occupied_[size_t(cell)] = true; }
  void occupy(const geometry::Vec2& px) { occupy(cellOf(px)); }

 private:
  int cell_size_, cols_, rows_;
  std::vector<bool> occupied_;
};

// Smaller eigenvalue of the structure tensor over the 8x8 box [u-4, u+4) x [v-4, v+4) of central
// differences, normalised by 2 * 64; 0 within 5 px of the border (rpg_vikit shiTomasiScore).
double shiTomasiScore(const cv::Mat& image, int u, int v);

// FAST (9/16, non-maximum suppressed) corners of one level with their Shi-Tomasi scores, in
// level-0 coordinates.
std::vector<Corner> levelCorners(const cv::Mat& level_image, int level, int fast_threshold);

// At most one feature per free cell: the best-scoring corner of all levels, kept when its score
// exceeds min_score; at most max_features (highest scores first). Order: by cell index.
std::vector<Corner> detectFeatures(const ImagePyramid& pyramid, const DetectorOptions& options,
                                   const FeatureGrid& occupied);

}  // namespace cnnsvo::image
