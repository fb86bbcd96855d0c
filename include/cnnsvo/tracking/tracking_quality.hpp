#pragma once
// Tracking quality (rpg_svo setTrackingQuality, reference section 2.10): a frame is tracked
// insufficiently when too few map points were matched, or when the number dropped by too much
// since the last frame (a sudden occlusion or blur: better to re-localise than to trust it).
namespace cnnsvo::tracking {

enum class TrackingQuality { Good, Insufficient };

struct TrackingQualityOptions {
  int min_features = 50;    // quality_min_fts
  int max_drop = 150;       // quality_max_drop_fts (CNN-SVO; SVO 1.0: 40)
  int max_features = 200;   // max_fts: the last count is capped at it before the drop test
};

TrackingQuality trackingQuality(int matches, int last_matches, const TrackingQualityOptions& o);

}  // namespace cnnsvo::tracking
