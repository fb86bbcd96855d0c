#pragma once
// 3-D map points and their observations (rpg_svo point.h). A point is observed by features of
// keyframes; tracking frames match it without becoming observations (unless they turn into a
// keyframe). Its quality bookkeeping decides what the reprojector tries first and when it is
// deleted (reference section 2.7 / 2.12).
#include <optional>
#include <vector>

#include "cnnsvo/geometry/se3.hpp"

namespace cnnsvo::map {

class Frame;

// GOOD > UNKNOWN > CANDIDATE > DELETED: the order the reprojector tries points in a cell.
enum class PointType { Deleted = 0, Candidate = 1, Unknown = 2, Good = 3 };

struct Observation {
  Frame* keyframe = nullptr;  // owned by the Map; removed from here when it is removed
  int feature = -1;                 // index into keyframe->features()
};

struct PointQualityOptions {
  int good_after_successes = 10;     // UNKNOWN -> GOOD after more than this many matches
  int unknown_max_failures = 15;     // UNKNOWN deleted after more than this many failures
  int candidate_max_failures = 30;   // CANDIDATE deleted after more than this many failures
};

struct MapPoint {
  int id = 0;
  geometry::Vec3 position_world = geometry::Vec3::Zero();
  PointType type = PointType::Unknown;
  std::vector<Observation> observations;
  int n_succeeded_reproj = 0, n_failed_reproj = 0;
  // The frame whose reprojection outcome the two numbers above hold last, that outcome (1: a
  // match; -n: n failures), and the type before and after it was counted.
  int last_counted_frame = -1, last_counted_outcome = 0;
  PointType type_before_last_count = PointType::Unknown, type_after_last_count = PointType::Unknown;
  int last_structure_optim_frame = -1;  // oldest first in structure optimisation

  // The observation whose viewing ray (keyframe centre -> point) is closest in angle to the
  // ray from `camera_centre_world`; none when every one is more than 60 degrees off (SVO
  // getCloseViewObs), since the patch would look too different.
  std::optional<Observation> closestViewObservation(const geometry::Vec3& camera_centre_world) const;
  void removeObservation(const Frame* keyframe);

  // Frame `frame_id`'s reprojection outcome: matched, or `failures` failures (a candidate out of
  // view: 3). A frame is one look at the point however often it is tracked: relocalisation
  // tracks a frame twice, and the later attempt (the one accepted, if any) replaces the earlier
  // one's counts and the type change they made (a deleted point stays deleted: the reprojector
  // does not try it again; a type someone else changed meanwhile stays too).
  void recordReprojection(int frame_id, bool matched, int failures = 1, const PointQualityOptions& o = {});
  // Quality bookkeeping after a reprojection attempt.
  void recordMatch(const PointQualityOptions& o = {});
  void recordFailure(const PointQualityOptions& o = {});
};

}  // namespace cnnsvo::map
