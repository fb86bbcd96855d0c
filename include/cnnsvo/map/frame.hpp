#pragma once
// Frames, their features and the 3-D points those observe (rpg_svo frame.h / feature.h /
// point.h). A Frame owns its image pyramid and features; points are shared between the
// frames that observe them.
#include <memory>
#include <optional>
#include <vector>

#include "cnnsvo/geometry/pinhole_camera.hpp"
#include "cnnsvo/geometry/se3.hpp"
#include "cnnsvo/image/image_pyramid.hpp"
#include "cnnsvo/map/point.hpp"

namespace cnnsvo::map {

// A FAST corner (CNN-SVO detects no edgelets) and what it observes.
struct Feature {
  geometry::Vec2 px = geometry::Vec2::Zero();  // level-0 pixel
  geometry::Vec3 bearing = geometry::Vec3::UnitZ();  // unit vector through px
  int level = 0;                                // pyramid level it was detected on
  double score = 0;
  std::shared_ptr<MapPoint> point;              // null until triangulated / seeded

  // In a keyframe: whether the feature observes a point of the map, alive and not a candidate.
  // A converged seed's feature sits in its keyframe only as the candidate's anchor (SVO adds
  // it at promotion), so the keyframe's overlap, key points and BA leave it out.
  bool observesMapPoint() const {
    return point && point->type != PointType::Deleted && point->type != PointType::Candidate;
  }
};

class Frame {
 public:
  // Builds the pyramid of a CV_8UC1 image of the camera's size; throws std::invalid_argument
  // for another size or type.
  Frame(int id, double timestamp, std::shared_ptr<const geometry::PinholeCamera> camera,
        const cv::Mat& image, int pyramid_levels);

  int id() const { return id_; }
  double timestamp() const { return timestamp_; }
  const geometry::PinholeCamera& camera() const { return *camera_; }
  const image::ImagePyramid& pyramid() const { return pyramid_; }
  const cv::Mat& image(int level = 0) const { return pyramid_[level]; }

  // Pose: T_cam_world maps world points into this camera (SVO's T_f_w).
  const geometry::SE3& T_cam_world() const { return T_cam_world_; }
  geometry::SE3 T_world_cam() const { return T_cam_world_.inverse(); }
  void setPose(const geometry::SE3& T_cam_world) { T_cam_world_ = T_cam_world; }
  geometry::Vec3 cameraCentreWorld() const { return T_world_cam().translation(); }

  std::vector<Feature>& features() { return features_; }
  const std::vector<Feature>& features() const { return features_; }
  // A feature at px with its bearing computed from the camera.
  Feature& addFeature(const geometry::Vec2& px, int level, double score);

  bool isKeyframe() const { return is_keyframe_; }
  void setKeyframe(bool k) { is_keyframe_ = k; }

  // A keyframe that fixes the gauge of a map restarted by a depth-prior recovery (the recovery
  // keyframe and the first keyframe tracked on it): local BA holds its pose.
  bool holdsGauge() const { return holds_gauge_; }
  void setHoldsGauge(bool h) { holds_gauge_ = h; }

  // Up to five features with points that span the image (the one closest to the centre and
  // the outermost one of each quadrant, SVO's key points): a keyframe overlaps a view when one
  // of them is visible in it. Computed by updateKeyPoints() when the frame becomes a keyframe.
  void updateKeyPoints();
  // updateKeyPoints() again when one of the key points no longer observes a map point (SVO's
  // removeKeyPoint), so the keyframe keeps showing its overlap.
  void refreshDeadKeyPoints();
  const std::vector<int>& keyPoints() const { return key_points_; }

  // Features with a point that is not deleted.
  int pointCount() const;
  // Median and minimum z of those points in this camera (SVO getSceneDepth); nullopt without.
  struct SceneDepth {
    double median = 0, min = 0;
  };
  std::optional<SceneDepth> sceneDepth() const;

 private:
  int id_;
  double timestamp_;
  std::shared_ptr<const geometry::PinholeCamera> camera_;
  image::ImagePyramid pyramid_;
  geometry::SE3 T_cam_world_;
  std::vector<Feature> features_;
  std::vector<int> key_points_;
  bool is_keyframe_ = false;
  bool holds_gauge_ = false;
};

}  // namespace cnnsvo::map
