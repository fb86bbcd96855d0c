// Pose optimisation with gross outliers: the pose is recovered and the outliers are flagged.
#include <gtest/gtest.h>

#include <random>

#include "cnnsvo/tracking/pose_optimizer.hpp"

using namespace cnnsvo;
using geometry::SE3;
using geometry::SO3;
using geometry::Vec2;
using geometry::Vec3;

namespace {
constexpr double kFocal = 718.856;

struct Scene {
  SE3 T_cam_world;
  std::vector<tracking::PoseObservation> obs;
  std::vector<bool> is_outlier;
};

// 200 points 4-40 m in front of a camera (a KITTI-like field of view), observed with 0.3 px
// noise; `outlier_fraction` of them replaced by observations anywhere in the image.
Scene makeScene(double outlier_fraction, unsigned seed) {
  std::mt19937 rng(seed);
  std::uniform_real_distribution<double> depth(4, 40), ux(-0.85, 0.85), uy(-0.26, 0.26), u01(0, 1);
  std::normal_distribution<double> noise(0.0, 0.3 / kFocal);
  Scene s;
  s.T_cam_world = SE3(SO3::exp({0.02, -0.4, 0.01}), Vec3(3.0, -0.2, 12.0));
  const SE3 T_world_cam = s.T_cam_world.inverse();
  for (int i = 0; i < 200; ++i) {
    const double z = depth(rng);
    const Vec2 xy(ux(rng), uy(rng));
    tracking::PoseObservation o;
    o.point_world = T_world_cam * Vec3(xy.x() * z, xy.y() * z, z);
    const bool outlier = u01(rng) < outlier_fraction;
    o.unit_plane = outlier ? Vec2(ux(rng), uy(rng)) : Vec2(xy + Vec2(noise(rng), noise(rng)));
    s.obs.push_back(o);
    s.is_outlier.push_back(outlier);
  }
  return s;
}
}  // namespace

TEST(PoseOptimizer, RecoversThePoseWithTwentyPercentGrossOutliers) {
  const Scene s = makeScene(0.2, 1);
  const SE3 initial = SE3(SO3::exp(Vec3(0.01, 0.02, -0.015)), Vec3(0.08, -0.05, 0.1)) * s.T_cam_world;
  const auto r = tracking::optimizePose(initial, s.obs, kFocal);
  const SE3 error = r.T_cam_world * s.T_cam_world.inverse();
  EXPECT_LT(error.translation().norm(), 0.01);
  EXPECT_LT(error.rotation().angle() * 180 / M_PI, 0.02);
  EXPECT_LT(r.inlier_rms_px, 0.6);
  // Every gross outlier that misses by more than 2 px is flagged; no true inlier is.
  int flagged_inliers = 0, missed_outliers = 0;
  for (size_t i = 0; i < s.obs.size(); ++i) {
    const Vec3 p = s.T_cam_world * s.obs[i].point_world;
    const double true_error_px = (Vec2(p.x() / p.z(), p.y() / p.z()) - s.obs[i].unit_plane).norm() * kFocal;
    if (!s.is_outlier[i]) flagged_inliers += !r.inlier[i];
    if (s.is_outlier[i] && true_error_px > 2.5) missed_outliers += r.inlier[i];
  }
  EXPECT_EQ(flagged_inliers, 0);
  EXPECT_EQ(missed_outliers, 0);
  EXPECT_GT(r.outliers, 30);
}

TEST(PoseOptimizer, WithoutOutliersTheOptimumIsTheTruthUpToNoise) {
  const Scene s = makeScene(0.0, 2);
  cnnsvo::geometry::Vec6 xi;  // start 2 cm and about 0.6 deg away from the truth
  xi << 0.02, -0.01, 0.015, 0.005, -0.008, 0.004;
  const auto r = tracking::optimizePose(SE3::exp(xi) * s.T_cam_world, s.obs, kFocal);
  const SE3 error = r.T_cam_world * s.T_cam_world.inverse();
  EXPECT_LT(error.translation().norm(), 0.01);
  EXPECT_EQ(r.outliers, 0);
  EXPECT_NEAR(r.inlier_rms_px, 0.3 * std::sqrt(2.0), 0.1);  // 2-D noise of 0.3 px per axis
}

TEST(PoseOptimizer, PointsBehindTheCameraAreOutliers) {
  Scene s = makeScene(0.0, 3);
  // The point mirrored through the camera centre: it projects onto its own observation (0 px
  // error), so only the depth test can make it an outlier.
  s.obs[0].point_world = s.T_cam_world.inverse() * (-(s.T_cam_world * s.obs[0].point_world));
  const auto r = tracking::optimizePose(s.T_cam_world, s.obs, kFocal);
  EXPECT_FALSE(r.inlier[0]);
  EXPECT_EQ(r.outliers, 1);
}

TEST(PoseOptimizer, TheOutlierThresholdIsTwoPixels) {
  // Ten observations 3 px from their point's projection (over poseoptim_thresh 2 px) and ten
  // 1.5 px (under it), set from the exact projection (not the scene's 0.3 px noise); the other
  // 180 hold the pose at the truth to well under 0.1 px, so those errors stay what they were made.
  Scene s = makeScene(0.0, 4);
  for (int i = 0; i < 20; ++i) {
    const double px = i < 10 ? 3.0 : 1.5;
    const double angle = 0.7 * i;
    const Vec3 p = s.T_cam_world * s.obs[size_t(i)].point_world;
    s.obs[size_t(i)].unit_plane =
        Vec2(p.x() / p.z(), p.y() / p.z()) + px / kFocal * Vec2(std::cos(angle), std::sin(angle));
  }
  const auto r = tracking::optimizePose(s.T_cam_world, s.obs, kFocal);
  for (int i = 0; i < 20; ++i) EXPECT_EQ(bool(r.inlier[size_t(i)]), i >= 10) << "observation " << i;
  EXPECT_EQ(r.outliers, 10);
}
