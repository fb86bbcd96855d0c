#pragma once
// SVO's own initialisation (rpg_svo initialization.cpp, KltHomographyInit; reference 2.5), for
// runs without a depth prior: FAST features on the first frame, tracked by pyramidal KLT into
// every following frame; once their median displacement reaches init_min_disparity, a
// homography between the two views (RANSAC on the unit plane), its decomposition, the two-view
// triangulation of every track, and the map at an arbitrary scale (median depth = map_scale).
//
// Where this differs from the original, deliberately: the candidate motions are OpenCV's
// homography decompositions and the essential matrix's motion (a street is not a plane: SVO's
// homography alone explained 25 of 50+ tracks of a synthetic drive at 50 px disparity), and the
// one that puts the most tracks in front of both cameras within the reprojection threshold is
// taken (the cheirality test PTAM's and SVO's selection approximates); the first frame is not
// a keyframe until the map exists.
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "cnnsvo/config/vo_parameters.hpp"
#include "cnnsvo/map/frame.hpp"

namespace cnnsvo::tracking {

struct KltInitResult {
  enum class Kind { Failure, NoKeyframe, Success } kind = Kind::Failure;
  std::string why;            // Failure / NoKeyframe: the numbers that decided
  int tracked = 0;            // KLT tracks alive
  double median_disparity = 0;
  int inliers = 0;            // Success: triangulated points kept
  geometry::SE3 T_cur_ref;    // Success: the second frame's pose relative to the first
  // Success: for each kept track, its pixel in both frames and its point in the first camera.
  std::vector<geometry::Vec2> px_ref, px_cur;
  std::vector<geometry::Vec3> points_ref;
};

class KltHomographyInit {
 public:
  explicit KltHomographyInit(config::VoParameters parameters, int max_features = 200);

  // Detects the features to track; false (and nothing kept) with fewer than 100.
  bool addFirstFrame(const std::shared_ptr<map::Frame>& frame);
  KltInitResult addSecondFrame(const map::Frame& frame);
  const std::shared_ptr<map::Frame>& firstFrame() const { return first_; }
  int featureCount() const { return int(px_ref_.size()); }

 private:
  config::VoParameters p_;
  int max_features_;
  std::shared_ptr<map::Frame> first_;
  std::vector<geometry::Vec2> px_ref_, px_cur_;  // tracks: where they started, where they are
};

}  // namespace cnnsvo::tracking
