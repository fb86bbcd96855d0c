#pragma once
// The constant-velocity motion model (CNN-SVO use_motion_model, and its fallback for blank or
// over-exposed frames): the next pose repeats the last frame-to-frame motion,
// T_next_world = (T_last_world T_prev_world^-1) T_last_world.
#include <optional>

#include "cnnsvo/geometry/se3.hpp"

namespace cnnsvo::tracking {

class ConstantVelocityModel {
 public:
  // A tracked (or extrapolated) pose of the newest frame.
  void update(const geometry::SE3& T_cam_world) {
    if (last_) velocity_ = T_cam_world * last_->inverse();  // T_new_last
    last_ = T_cam_world;
  }
  // The prior of the next frame: the last pose moved once more by the last motion; the last
  // pose itself until two poses are known.
  geometry::SE3 predict() const {
    if (!last_) return geometry::SE3();
    return velocity_ ? *velocity_ * *last_ : *last_;
  }
  bool hasVelocity() const { return velocity_.has_value(); }
  // The newest frame is at `T_cam_world`, but its motion from the last pose was not measured
  // (the last pose was extrapolated, or this one is): the velocity stays the last measured one.
  void moveTo(const geometry::SE3& T_cam_world) { last_ = T_cam_world; }
  // Forget the history: the last pose is `T_cam_world`, no velocity yet (an initialisation that
  // placed the frames before it only afterwards).
  void restart(const geometry::SE3& T_cam_world) {
    last_ = T_cam_world;
    velocity_.reset();
  }
  // T_new_last of the last update (identity before two poses).
  geometry::SE3 velocity() const { return velocity_ ? *velocity_ : geometry::SE3(); }

 private:
  std::optional<geometry::SE3> last_, velocity_;
};

}  // namespace cnnsvo::tracking
