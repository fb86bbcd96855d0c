#include "cnnsvo/map/map.hpp"

#include <algorithm>
#include <set>

namespace cnnsvo::map {

void Map::addKeyframe(std::shared_ptr<Frame> keyframe) {
  keyframe->setKeyframe(true);
  auto& features = keyframe->features();
  for (int i = 0; i < int(features.size()); ++i) {
    const auto& point = features[size_t(i)].point;
    if (!point || point->type == PointType::Deleted) continue;
    if (point->type == PointType::Candidate) {  // promoted: a map point with a fresh record
      point->type = PointType::Unknown;
      point->n_failed_reproj = 0;  // SVO's addCandidatePointToFrame
    }
    point->observations.push_back({keyframe.get(), i});
  }
  keyframe->updateKeyPoints();
  keyframes_.push_back(std::move(keyframe));
}

void Map::removeKeyframe(const Frame* keyframe) {
  const auto it = std::find_if(keyframes_.begin(), keyframes_.end(),
                               [&](const auto& k) { return k.get() == keyframe; });
  if (it == keyframes_.end()) return;
  for (const Feature& f : (*it)->features()) {
    if (!f.point) continue;
    f.point->removeObservation(keyframe);
    if (f.point->type == PointType::Deleted) continue;  // culled before: not a point of the map
    // A candidate has one observation, in the keyframe whose seed it was: it goes with it
    // (rpg_svo removeFrameCandidates); a map point goes with fewer than two.
    const bool candidate = f.point->type == PointType::Candidate;
    if (f.point->observations.size() >= (candidate ? 1u : 2u)) continue;
    if (!candidate) retired_points_.push_back(f.point->position_world);
    f.point->type = PointType::Deleted;
  }
  retired_.push_back({(*it)->id(), (*it)->T_world_cam()});
  keyframes_.erase(it);
}

void Map::reset() {
  keyframes_.clear();
  candidates_.clear();
}

bool Map::contains(const Frame* keyframe) const {
  return std::any_of(keyframes_.begin(), keyframes_.end(),
                     [&](const auto& k) { return k.get() == keyframe; });
}

void Map::removeFarthestKeyframe(const geometry::Vec3& position_world) {
  if (keyframes_.empty()) return;
  const auto farthest = std::max_element(
      keyframes_.begin(), keyframes_.end(), [&](const auto& a, const auto& b) {
        return (a->cameraCentreWorld() - position_world).squaredNorm() <
               (b->cameraCentreWorld() - position_world).squaredNorm();
      });
  removeKeyframe(farthest->get());
}

std::vector<std::shared_ptr<Frame>> Map::overlappingKeyframes(const Frame& frame,
                                                              int max_keyframes) const {
  std::vector<std::pair<double, std::shared_ptr<Frame>>> close;
  const geometry::Vec3 centre = frame.cameraCentreWorld();
  for (const auto& kf : keyframes_) {
    if (kf.get() == &frame) continue;
    // Points die in the tracker and in BA; their key points are replaced where they are used.
    kf->refreshDeadKeyPoints();
    bool visible = false;
    for (int i : kf->keyPoints()) {
      const Feature& f = kf->features()[size_t(i)];
      if (!f.observesMapPoint()) continue;
      const geometry::Vec3 p = frame.T_cam_world() * f.point->position_world;
      if (p.z() > 0 && frame.camera().isInFrame(frame.camera().project(p))) {
        visible = true;
        break;
      }
    }
    if (visible) close.emplace_back((kf->cameraCentreWorld() - centre).squaredNorm(), kf);
  }
  std::stable_sort(close.begin(), close.end(),
                   [](const auto& a, const auto& b) { return a.first < b.first; });
  std::vector<std::shared_ptr<Frame>> out;
  for (auto& [d, kf] : close) {
    if (int(out.size()) >= max_keyframes) break;
    out.push_back(kf);
  }
  return out;
}

std::shared_ptr<Frame> Map::closestKeyframe(const Frame& frame) const {
  auto close = overlappingKeyframes(frame, 1);
  return close.empty() ? nullptr : close.front();
}

void Map::pruneCandidates() {
  // Deleted ones, and promoted ones (a keyframe observed them: they are map points now).
  candidates_.erase(std::remove_if(candidates_.begin(), candidates_.end(),
                                   [](const auto& p) { return p->type != PointType::Candidate; }),
                    candidates_.end());
}

std::vector<std::shared_ptr<MapPoint>> Map::points() const {
  std::vector<std::shared_ptr<MapPoint>> out;
  std::set<const MapPoint*> seen;
  for (const auto& kf : keyframes_)
    for (const Feature& f : kf->features())
      if (f.point && f.point->type != PointType::Deleted && seen.insert(f.point.get()).second)
        out.push_back(f.point);
  return out;
}

}  // namespace cnnsvo::map
