// The constant-velocity model and keyframe selection: known answers.
#include <gtest/gtest.h>

#include "cnnsvo/tracking/keyframe_selection.hpp"
#include "cnnsvo/tracking/motion_model.hpp"

using namespace cnnsvo;
using geometry::SE3;
using geometry::SO3;
using geometry::Vec3;

namespace {
// T_cam_world of a camera at `centre` looking along +z, turned by `yaw` about y.
SE3 cameraAt(const Vec3& centre, double yaw = 0) {
  return SE3(SO3::exp(Vec3(0, yaw, 0)), centre).inverse();
}
}  // namespace

TEST(ConstantVelocity, RepeatsTheLastMotion) {
  tracking::ConstantVelocityModel m;
  EXPECT_LT(m.predict().log().norm(), 1e-15);  // nothing known: identity
  m.update(cameraAt(Vec3(0, 0, 0)));
  EXPECT_FALSE(m.hasVelocity());
  EXPECT_LT((m.predict().inverse().translation()).norm(), 1e-15);  // the last pose
  m.update(cameraAt(Vec3(0.1, 0, 1.0), 0.02));
  // Moving 1 m forward-right and turning 0.02 rad per frame: the next camera is there again.
  const SE3 expected = cameraAt(Vec3(0.1, 0, 1.0), 0.02) * cameraAt(Vec3(0, 0, 0)).inverse() *
                       cameraAt(Vec3(0.1, 0, 1.0), 0.02);
  EXPECT_LT((m.predict().inverse() * expected).log().norm(), 1e-12);
  // Straight motion extrapolates linearly, also over several frames without measurements.
  tracking::ConstantVelocityModel straight;
  straight.update(cameraAt(Vec3(0, 0, 0)));
  straight.update(cameraAt(Vec3(0, 0, 1)));
  for (int blank = 0; blank < 3; ++blank) straight.update(straight.predict());
  EXPECT_NEAR(straight.predict().inverse().translation().z(), 5.0, 1e-12);
}

TEST(ConstantVelocity, AnUnmeasuredMoveKeepsTheLastVelocity) {
  // 1 m per frame along z, then a pose found 0.5 m behind the last one (after extrapolated
  // frames): the next prior is 1 m ahead of it, not the 0.5 m step back repeated.
  tracking::ConstantVelocityModel m;
  m.update(cameraAt(Vec3(0, 0, 0)));
  m.update(cameraAt(Vec3(0, 0, 1)));
  m.moveTo(cameraAt(Vec3(0, 0, 0.5)));
  EXPECT_NEAR(m.predict().inverse().translation().z(), 1.5, 1e-12);
  m.update(cameraAt(Vec3(0, 0, 1.2)));  // measured again: 0.7 m
  EXPECT_NEAR(m.predict().inverse().translation().z(), 1.9, 1e-12);
}

TEST(KeyframeSelection, SvoDistanceTestScalesWithSceneDepth) {
  const std::vector<Vec3> kfs{Vec3(0, 0, 0)};
  // 10 m scene depth, min_distance 0.12 (SVO 1.0): 1.2 m sideways, 1.56 m forward, 0.96 m up.
  EXPECT_FALSE(tracking::farFromKeyframes(cameraAt(Vec3(1.1, 0, 0)), kfs, 10, 0.12));
  EXPECT_TRUE(tracking::farFromKeyframes(cameraAt(Vec3(1.3, 0, 0)), kfs, 10, 0.12));
  EXPECT_FALSE(tracking::farFromKeyframes(cameraAt(Vec3(0, 0, 1.5)), kfs, 10, 0.12));
  EXPECT_TRUE(tracking::farFromKeyframes(cameraAt(Vec3(0, 0, 1.6)), kfs, 10, 0.12));
  EXPECT_TRUE(tracking::farFromKeyframes(cameraAt(Vec3(0, 1.0, 0)), kfs, 10, 0.12));
  // Twice the scene depth: the same motion is no longer far.
  EXPECT_FALSE(tracking::farFromKeyframes(cameraAt(Vec3(1.3, 0, 0)), kfs, 20, 0.12));
  // Close to any one overlapping keyframe is enough to need none.
  EXPECT_FALSE(tracking::farFromKeyframes(cameraAt(Vec3(5, 0, 0)), {Vec3(0, 0, 0), Vec3(5, 0, 0.1)},
                                          10, 0.12));
}

TEST(KeyframeSelection, CnnSvoAddsAKeyframeWhenFewMatchesRemain) {
  const std::vector<Vec3> kfs{Vec3(0, 0, 0)};
  const SE3 near = cameraAt(Vec3(0, 0, 0.05));  // 5 cm at 10 m depth: closer than 0.01 * 1.3 * 10
  EXPECT_FALSE(tracking::needNewKeyframe(near, kfs, 10, 150));
  EXPECT_TRUE(tracking::needNewKeyframe(near, kfs, 10, 100));  // <= min_num_features_kf
  EXPECT_TRUE(tracking::needNewKeyframe(cameraAt(Vec3(0, 0, 0.2)), kfs, 10, 150));  // far
}
