#include "cnnsvo/tracking/reprojector.hpp"

#include <algorithm>
#include <numeric>
#include <random>
#include <unordered_set>

namespace cnnsvo::tracking {

namespace {
struct Candidate {
  std::shared_ptr<map::MapPoint> point;
  geometry::Vec2 px;
};
}  // namespace

Reprojector::Reprojector(int image_width, int image_height, ReprojectorOptions options)
    : options_(options),
      cols_((image_width + options.cell_size - 1) / options.cell_size),
      rows_((image_height + options.cell_size - 1) / options.cell_size) {
  cell_order_.resize(size_t(cols_) * size_t(rows_));
  std::iota(cell_order_.begin(), cell_order_.end(), 0);
  // A random but fixed visiting order (SVO shuffles once), so that the cap on matches does not
  // always cut the bottom of the image. Fisher-Yates with mt19937 (its output is specified by
  // the standard, unlike std::shuffle's use of it): the same order on every platform.
  std::mt19937 rng(options.cell_order_seed);
  for (size_t i = cell_order_.size(); i > 1; --i) std::swap(cell_order_[i - 1], cell_order_[rng() % i]);
}

ReprojectionResult Reprojector::reprojectMap(map::Frame& frame, map::Map& map) const {
  ReprojectionResult result;
  std::vector<std::vector<Candidate>> grid(cell_order_.size());
  const auto& cam = frame.camera();
  const auto project = [&](const std::shared_ptr<map::MapPoint>& p) -> bool {
    const geometry::Vec3 xyz = frame.T_cam_world() * p->position_world;
    if (xyz.z() <= 0) return false;
    const geometry::Vec2 px = cam.project(xyz);
    if (!cam.isInFrame(px, options_.border_px)) return false;
    const int cell = int(px.y()) / options_.cell_size * cols_ + int(px.x()) / options_.cell_size;
    grid[size_t(cell)].push_back({p, px});
    return true;
  };

  const auto keyframes = map.overlappingKeyframes(frame, options_.max_keyframes);
  result.overlapping_keyframes = int(keyframes.size());
  // Each point once per call, however many of the keyframes see it. Per call, not per frame
  // (SVO marks the point with the frame id): relocalisation tracks one frame twice, and the
  // second attempt must see the old map too.
  std::unordered_set<const map::MapPoint*> projected;
  size_t features = 0;
  for (const auto& kf : keyframes) features += kf->features().size();
  projected.reserve(features);  // one allocation per frame, not a rehash per growth
  for (const auto& kf : keyframes)
    for (const map::Feature& f : kf->features()) {
      // Candidates come from the map's list below, once.
      if (!f.observesMapPoint()) continue;
      if (!projected.insert(f.point.get()).second) continue;  // seen through another keyframe
      project(f.point);
    }
  for (const auto& c : map.candidates()) {
    // Listed until pruned below: a candidate that the last keyframe promoted is a map point now,
    // projected through that keyframe above, and not charged as a candidate when out of view.
    if (c->type != map::PointType::Candidate) continue;
    // A candidate that leaves the view loses quickly (SVO: 3 failures).
    if (!project(c)) c->recordReprojection(frame.id(), false, 3, options_.quality);
  }
  map.pruneCandidates();

  for (int cell : cell_order_) {
    if (result.matches >= options_.max_features) break;
    auto& points = grid[size_t(cell)];
    std::stable_sort(points.begin(), points.end(), [](const Candidate& a, const Candidate& b) {
      return int(a.point->type) > int(b.point->type);
    });
    for (const Candidate& c : points) {
      if (c.point->type == map::PointType::Deleted) continue;
      ++result.trials;
      const auto match = findMatchDirect(*c.point, frame, c.px, options_.matcher);
      // Once per frame, as SVO's one look: a second attempt (relocalisation) replaces the first.
      c.point->recordReprojection(frame.id(), match.has_value(), 1, options_.quality);
      if (!match) continue;
      map::Feature& f = frame.addFeature(match->px, match->level, 0.0);
      f.point = c.point;
      ++result.matches;
      break;  // one match per cell
    }
  }
  return result;
}

}  // namespace cnnsvo::tracking
