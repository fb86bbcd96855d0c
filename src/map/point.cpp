#include "cnnsvo/map/point.hpp"

#include <algorithm>

#include "cnnsvo/map/frame.hpp"

namespace cnnsvo::map {

std::optional<Observation> MapPoint::closestViewObservation(
    const geometry::Vec3& camera_centre_world) const {
  const geometry::Vec3 ray = (camera_centre_world - position_world).normalized();
  constexpr double kMinCos = 0.5;  // 60 degrees
  std::optional<Observation> best;
  double best_cos = kMinCos;
  for (const Observation& o : observations) {
    const double c = (o.keyframe->cameraCentreWorld() - position_world).normalized().dot(ray);
    if (c > best_cos || (!best && c >= kMinCos)) {
      best = o;
      best_cos = c;
    }
  }
  return best;
}

void MapPoint::removeObservation(const Frame* keyframe) {
  observations.erase(std::remove_if(observations.begin(), observations.end(),
                                    [&](const Observation& o) { return o.keyframe == keyframe; }),
                     observations.end());
}

void MapPoint::recordReprojection(int frame_id, bool matched, int failures, const PointQualityOptions& o) {
  if (last_counted_frame == frame_id) {  // the earlier attempt's counts go, and its promotion
    n_succeeded_reproj = std::max(0, n_succeeded_reproj - std::max(last_counted_outcome, 0));
    n_failed_reproj = std::max(0, n_failed_reproj + std::min(last_counted_outcome, 0));
    if (type == type_after_last_count && type != PointType::Deleted) type = type_before_last_count;
  }
  last_counted_frame = frame_id;
  last_counted_outcome = matched ? 1 : -failures;
  type_before_last_count = type;
  if (matched) recordMatch(o);
  for (int i = 0; i < -last_counted_outcome; ++i) recordFailure(o);
  type_after_last_count = type;
}

void MapPoint::recordMatch(const PointQualityOptions& o) {
  ++n_succeeded_reproj;
  if (type == PointType::Unknown && n_succeeded_reproj > o.good_after_successes)
    type = PointType::Good;
}

void MapPoint::recordFailure(const PointQualityOptions& o) {
  ++n_failed_reproj;
  if (type == PointType::Unknown && n_failed_reproj > o.unknown_max_failures)
    type = PointType::Deleted;
  else if (type == PointType::Candidate && n_failed_reproj > o.candidate_max_failures)
    type = PointType::Deleted;
}

}  // namespace cnnsvo::map
