#include "cnnsvo/tracking/detector_options.hpp"

namespace cnnsvo::tracking {

image::DetectorOptions detectorOptions(const config::VoParameters& p, int max_features) {
  image::DetectorOptions o;
  o.cell_size = p.grid_size;
  o.levels = p.n_pyr_levels;
  o.fast_threshold = p.fast_threshold;
  o.min_score = p.triang_min_corner_score;
  o.max_features = max_features;
  return o;
}

}  // namespace cnnsvo::tracking
