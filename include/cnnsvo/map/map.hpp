#pragma once
// The map: keyframes (each with its features and their points) and the candidate points
// (converged seeds not yet observed by a keyframe) (rpg_svo map.h). Single-threaded here; the
// system issue puts it behind the mapping thread's lock.
#include <memory>
#include <mutex>
#include <vector>

#include "cnnsvo/map/frame.hpp"

namespace cnnsvo::map {

// A keyframe that left the map (the map size limit): its frame id and its pose as it left,
// which nothing refines any more.
struct RetiredKeyframe {
  int id = 0;
  geometry::SE3 T_world_cam;
};

class Map {
 public:
  // Adds a keyframe: marks it, computes its key points and makes its features observations of
  // their points.
  void addKeyframe(std::shared_ptr<Frame> keyframe);
  // Removes a keyframe and its observations; points left with fewer than two observations
  // are deleted (SVO removePtFrameRef), and so are the candidates it anchored. Its pose is
  // kept among the retired keyframes, the positions of the map points it deleted among the
  // retired points.
  void removeKeyframe(const Frame* keyframe);
  // Drops every keyframe and candidate (a restarted initialisation); point ids go on counting,
  // so that an id names one point over the whole run (BA orders its points by id).
  void reset();
  // Removes the keyframe farthest from `position_world` (SVO's map size limit).
  void removeFarthestKeyframe(const geometry::Vec3& position_world);

  const std::vector<std::shared_ptr<Frame>>& keyframes() const { return keyframes_; }
  // The keyframes removed so far, in the order they left (a reset's are not: they were a
  // start given up): with keyframes(), the run's keyframe trajectory. 64 bytes each, the
  // keyframe's images and features gone with it.
  const std::vector<RetiredKeyframe>& retiredKeyframes() const { return retired_; }
  // Where the map points that left with their keyframes were as they left (24 bytes each; not
  // the candidates, which no second view confirmed, nor points culled as outliers): with
  // points(), every point of the run.
  const std::vector<geometry::Vec3>& retiredPoints() const { return retired_points_; }
  std::size_t size() const { return keyframes_.size(); }
  bool empty() const { return keyframes_.empty(); }
  bool contains(const Frame* keyframe) const;

  // Keyframes with a key point in front of `frame` and inside its image, closest (camera
  // centre distance) first, at most `max_keyframes`. SVO sorts by the distance of the T_f_w
  // translations (-R C), which far from the origin measures the rotation more than the
  // position (5 degrees at 500 m: 43 m).
  std::vector<std::shared_ptr<Frame>> overlappingKeyframes(const Frame& frame,
                                                           int max_keyframes) const;
  // The closest overlapping keyframe other than `frame` itself; null when none overlaps.
  std::shared_ptr<Frame> closestKeyframe(const Frame& frame) const;

  std::vector<std::shared_ptr<MapPoint>>& candidates() { return candidates_; }
  // Removes deleted and promoted candidates.
  void pruneCandidates();

  int newPointId() { return next_point_id_++; }
  // Points of all keyframes (each once), for output.
  std::vector<std::shared_ptr<MapPoint>> points() const;

 private:
  std::vector<std::shared_ptr<Frame>> keyframes_;
  std::vector<std::shared_ptr<MapPoint>> candidates_;
  std::vector<RetiredKeyframe> retired_;
  std::vector<geometry::Vec3> retired_points_;
  int next_point_id_ = 0;
};

// The lock of a map shared between threads (the tracker's mutex), or none: a lock that owns
// nothing when `map_mutex` is null (the map is one thread's alone).
inline std::unique_lock<std::mutex> lockIfShared(std::mutex* map_mutex) {
  return map_mutex ? std::unique_lock<std::mutex>(*map_mutex) : std::unique_lock<std::mutex>();
}

}  // namespace cnnsvo::map
