#pragma once
// Map reprojection (SVO section IV.B, rpg_svo reprojector.cpp): the points of the keyframes
// that overlap the new frame, and the candidate points, are projected into a grid over the
// image; in every cell the points are tried best quality first until one is matched by feature
// alignment (findMatchDirect), so matches spread over the image; at most max_features matches.
// Each success becomes a feature of the frame pointing at the point.
#include <cstdint>
#include <vector>

#include "cnnsvo/map/map.hpp"
#include "cnnsvo/tracking/matcher.hpp"

namespace cnnsvo::tracking {

struct ReprojectorOptions {
  int cell_size = 30;           // grid_size
  int max_features = 200;       // max_fts (CNN-SVO; SVO 1.0: 120)
  int max_keyframes = 20;       // Reprojector::Options::max_n_kfs (CNN-SVO; SVO 1.0: 10)
  int border_px = 8;            // projections closer to the border are not tried
  std::uint32_t cell_order_seed = 0;  // the fixed random order cells are visited in
  MatcherOptions matcher;
  map::PointQualityOptions quality;
};

struct ReprojectionResult {
  int matches = 0;                 // new features of the frame
  int trials = 0;                  // findMatchDirect calls
  int overlapping_keyframes = 0;
};

class Reprojector {
 public:
  Reprojector(int image_width, int image_height, ReprojectorOptions options = {});
  // `frame` has its pose estimate; its existing features are kept.
  ReprojectionResult reprojectMap(map::Frame& frame, map::Map& map) const;
  const ReprojectorOptions& options() const { return options_; }

 private:
  ReprojectorOptions options_;
  int cols_, rows_;
  std::vector<int> cell_order_;
};

}  // namespace cnnsvo::tracking
