#include "cnnsvo/tracking/tracking_quality.hpp"

#include <algorithm>

namespace cnnsvo::tracking {

TrackingQuality trackingQuality(int matches, int last_matches, const TrackingQualityOptions& o) {
  if (matches < o.min_features) return TrackingQuality::Insufficient;
  if (std::min(last_matches, o.max_features) - matches > o.max_drop)
    return TrackingQuality::Insufficient;
  return TrackingQuality::Good;
}

}  // namespace cnnsvo::tracking
