#pragma once
// Pose optimisation (SVO section IV.C, rpg_svo pose_optimizer.cpp): the camera pose that
// minimises the reprojection errors of known 3-D points on the unit plane, by Gauss-Newton with
// Tukey weights whose scale is the median absolute deviation of the errors; afterwards the
// observations with an error above the threshold (2 px) are flagged as outliers.
#include <vector>

#include "cnnsvo/geometry/se3.hpp"

namespace cnnsvo::tracking {

struct PoseObservation {
  geometry::Vec3 point_world;
  geometry::Vec2 unit_plane;  // the observed feature, undistorted: (x / z, y / z)
  // No level weight (SVO scales a match's error by 1 / 2^level): the frame handler's
  // measurement against it is at removeOutliersAfterPoseOptimization.
};

struct PoseOptimizationOptions {
  int max_iterations = 10;          // poseoptim_num_iter
  double outlier_threshold_px = 2;  // poseoptim_thresh
  double min_scale_px = 0.5;        // floor of the robust scale (the measurement noise)
  double eps = 1e-10;               // converged when the update is smaller
};

struct PoseOptimizationResult {
  geometry::SE3 T_cam_world;
  std::vector<bool> inlier;  // per observation
  int outliers = 0;
  double inlier_rms_px = 0;
  int iterations = 0;
};

// `focal_px` converts pixel thresholds to the unit plane (rpg_vikit errorMultiplier2).
PoseOptimizationResult optimizePose(const geometry::SE3& T_cam_world_initial,
                                    const std::vector<PoseObservation>& observations,
                                    double focal_px, const PoseOptimizationOptions& options = {});

}  // namespace cnnsvo::tracking
