// The tracking front end as a whole: map bookkeeping, structure optimisation, parameters, and
// tracking-only runs over rendered drives with exact depth (keyframe points from depth_gt).
#include <gtest/gtest.h>

#include <algorithm>
#include <random>
#include <set>
#include <tuple>

#include <cstdio>

#include <cmath>
#include <fstream>

#include <opencv2/imgproc.hpp>

#include "cnnsvo/config/vo_parameters.hpp"
#include "cnnsvo/error.hpp"
#include "cnnsvo/map/map.hpp"
#include "cnnsvo/mapping/vo_run.hpp"
#include "cnnsvo/depth/simulated_depth.hpp"
#include "cnnsvo/synth/parametric_path.hpp"
#include "cnnsvo/synth/synthetic_drive.hpp"
#include "cnnsvo/tracking/klt_homography_init.hpp"
#include "cnnsvo/tracking/reprojector.hpp"
#include "cnnsvo/tracking/structure_optimizer.hpp"
#include "cnnsvo/tracking/tracking_only.hpp"
#include "cnnsvo/tracking/tracking_quality.hpp"
#include "rendered_drive.hpp"
#include "temp_dir.hpp"

using namespace cnnsvo;
using geometry::SE3;
using geometry::SO3;
using geometry::Vec2;
using geometry::Vec3;

namespace {

std::shared_ptr<geometry::PinholeCamera> smallCamera() {
  return std::make_shared<geometry::PinholeCamera>(320, 240, 300, 300, 160, 120);
}

// A keyframe at `T_world_cam` observing `point` exactly.
std::shared_ptr<map::Frame> observingFrame(int id, const SE3& T_world_cam,
                                           const std::shared_ptr<map::MapPoint>& point,
                                           const std::shared_ptr<geometry::PinholeCamera>& cam) {
  auto f = std::make_shared<map::Frame>(id, id, cam, cv::Mat(240, 320, CV_8UC1, cv::Scalar(0)), 1);
  f->setPose(T_world_cam.inverse());
  map::Feature& ftr = f->addFeature(cam->project(f->T_cam_world() * point->position_world), 0, 1);
  ftr.point = point;
  return f;
}

// Renders a drive once; frames are handed out by index.
using test::RenderedDrive;
using test::renderDrive;

tracking::SequenceAccess access(const RenderedDrive& d) {
  tracking::SequenceAccess a;
  a.count = int(d.frames.size());
  a.read = [&d](int i, cv::Mat& image, cv::Mat& depth, SE3& T) {
    image = d.frames[size_t(i)].image;
    depth = d.frames[size_t(i)].depth;
    T = d.options.poses[size_t(i)];
  };
  return a;
}

}  // namespace

// ---------------------------------------------------------------- map

TEST(Map, ClosestViewObservationPrefersTheSmallestAngleAndRejectsBeyond60Degrees) {
  const auto cam = smallCamera();
  auto p = std::make_shared<map::MapPoint>();
  p->position_world = Vec3(0, 0, 10);
  // Keyframes looking at the point from 0, 30 and 50 degrees to the side.
  std::vector<std::shared_ptr<map::Frame>> kfs;
  map::Map m;
  for (int i = 0; i < 3; ++i) {
    const double a = std::vector<double>{0, 30, 50}[size_t(i)] * M_PI / 180;
    const Vec3 c = p->position_world - 10 * Vec3(std::sin(a), 0, std::cos(a));
    const SE3 T_world_cam(SO3::exp(Vec3(0, a, 0)), c);
    kfs.push_back(observingFrame(i, T_world_cam, p, cam));
    m.addKeyframe(kfs.back());
  }
  ASSERT_EQ(p->observations.size(), 3u);
  const auto view = [&](double deg) -> Vec3 {
    const double a = deg * M_PI / 180;
    return p->position_world - 10 * Vec3(std::sin(a), 0, std::cos(a));
  };
  EXPECT_EQ(p->closestViewObservation(view(-5))->keyframe, kfs[0].get());
  EXPECT_EQ(p->closestViewObservation(view(33))->keyframe, kfs[1].get());
  EXPECT_EQ(p->closestViewObservation(view(105))->keyframe, kfs[2].get());  // 55 degrees off
  EXPECT_FALSE(p->closestViewObservation(view(115)).has_value());           // 65 degrees off
}

TEST(Map, RemovingAKeyframeDeletesPointsLeftWithOneObservation) {
  const auto cam = smallCamera();
  auto p = std::make_shared<map::MapPoint>();
  p->position_world = Vec3(0.5, 0.2, 8);
  map::Map m;
  auto a = observingFrame(0, SE3(), p, cam);
  auto b = observingFrame(1, SE3(SO3(), Vec3(1, 0, 0)), p, cam);
  auto c = observingFrame(2, SE3(SO3(), Vec3(2, 0, 0)), p, cam);
  m.addKeyframe(a);
  m.addKeyframe(b);
  m.addKeyframe(c);
  m.removeKeyframe(b.get());
  EXPECT_EQ(p->type, map::PointType::Unknown) << "two observations remain";
  EXPECT_TRUE(m.retiredPoints().empty());
  m.removeFarthestKeyframe(Vec3(0, 0, 0));  // c is farther from the origin than a
  EXPECT_EQ(m.size(), 1u);
  EXPECT_EQ(m.keyframes().front().get(), a.get());
  EXPECT_EQ(p->type, map::PointType::Deleted);
  // The point that left is kept where it was, for map.ply; a candidate (one view, unconfirmed)
  // and a point culled before are not.
  ASSERT_EQ(m.retiredPoints().size(), 1u);
  EXPECT_EQ(m.retiredPoints()[0], p->position_world);
  auto culled = std::make_shared<map::MapPoint>();
  culled->position_world = Vec3(-0.1, 0, 9);
  auto d = observingFrame(3, SE3(SO3(), Vec3(3, 0, 0)), culled, cam);
  auto e = observingFrame(4, SE3(SO3(), Vec3(4, 0, 0)), culled, cam);
  m.addKeyframe(d);
  m.addKeyframe(e);
  culled->type = map::PointType::Deleted;
  // A candidate as the depth filter makes one: a feature of the keyframe whose seed it was.
  auto candidate = std::make_shared<map::MapPoint>();
  candidate->position_world = Vec3(0.1, 0, 9);
  candidate->type = map::PointType::Candidate;
  d->addFeature(cam->project(d->T_cam_world() * candidate->position_world), 0, 0.0).point = candidate;
  candidate->observations.push_back({d.get(), int(d->features().size()) - 1});
  m.removeKeyframe(d.get());
  m.removeKeyframe(e.get());
  EXPECT_EQ(candidate->type, map::PointType::Deleted);
  EXPECT_EQ(m.retiredPoints().size(), 1u);
}

TEST(Map, ARemovedKeyframeKeepsItsPoseInTheTrajectory) {
  // A bounded map's keyframes at the end of a run were once the whole keyframe trajectory: 20
  // keyframes, the last second of the drive, which a Sim3 fit matches to a few millimetres
  // whatever the drift before. A removed keyframe's pose is kept as it left; a reset's are not.
  const auto cam = smallCamera();
  auto p = std::make_shared<map::MapPoint>();
  p->position_world = Vec3(0.5, 0.2, 8);
  map::Map m;
  std::vector<std::shared_ptr<map::Frame>> kfs;
  for (int i = 0; i < 4; ++i) {
    kfs.push_back(observingFrame(10 + i, SE3(SO3::exp(Vec3(0, 0.01 * i, 0)), Vec3(i, 0, 0)), p, cam));
    m.addKeyframe(kfs.back());
  }
  const SE3 left_as = kfs[3]->T_world_cam();
  m.removeFarthestKeyframe(Vec3(0, 0, 0));  // kfs[3]
  kfs[3]->setPose(SE3());                   // what happens to the frame after it left is not its pose
  m.removeKeyframe(kfs[1].get());
  ASSERT_EQ(m.retiredKeyframes().size(), 2u);
  EXPECT_EQ(m.retiredKeyframes()[0].id, 13);
  EXPECT_LT((m.retiredKeyframes()[0].T_world_cam.matrix() - left_as.matrix()).norm(), 1e-12);
  EXPECT_EQ(m.retiredKeyframes()[1].id, 11);
  const auto poses = mapping::keyframePoses(m);
  ASSERT_EQ(poses.size(), 4u);
  for (int i = 0; i < 4; ++i) EXPECT_EQ(poses[size_t(i)].frame, 10 + i) << "by frame";
  EXPECT_LT((poses[3].T_world_cam.matrix() - left_as.matrix()).norm(), 1e-12);
  m.reset();
  EXPECT_EQ(mapping::keyframePoses(m).size(), 2u) << "the two retired ones; the reset's two dropped";
}

TEST(Map, RemovingAKeyframeDeletesTheCandidatesItAnchored) {
  // A candidate (a converged seed) is observed only by its seed's keyframe; without it the point
  // has no observation, and a later keyframe would promote it to a map point seen once
  // (rpg_svo removes a deleted frame's candidates). Another keyframe's candidate stays.
  const auto cam = smallCamera();
  map::Map m;
  const auto anchor = [&](int id, const Vec3& centre) {
    auto p = std::make_shared<map::MapPoint>();
    p->position_world = centre + Vec3(0.2, 0.1, 9);
    auto kf = observingFrame(id, SE3(SO3(), centre), p, cam);
    m.addKeyframe(kf);
    p->type = map::PointType::Candidate;  // as the depth filter makes them: after the keyframe
    m.candidates().push_back(p);
    return std::pair{kf, p};
  };
  const auto [first, gone] = anchor(0, Vec3(0, 0, 0));
  const auto [second, kept] = anchor(1, Vec3(1, 0, 0));
  m.removeKeyframe(first.get());
  EXPECT_EQ(gone->type, map::PointType::Deleted);
  EXPECT_EQ(kept->type, map::PointType::Candidate);
  m.pruneCandidates();
  ASSERT_EQ(m.candidates().size(), 1u);
  EXPECT_EQ(m.candidates().front(), kept);
}

TEST(Map, AResetMapKeepsCountingPointIds) {
  // A restarted initialisation empties the map; the points it makes next must not reuse the
  // ids of points that may still be referenced (BA keys its points by id).
  const auto cam = smallCamera();
  map::Map m;
  auto p = std::make_shared<map::MapPoint>();
  p->position_world = Vec3(0, 0, 9);
  m.addKeyframe(observingFrame(0, SE3(), p, cam));
  m.candidates().push_back(std::make_shared<map::MapPoint>());
  const int before = m.newPointId();
  m.reset();
  EXPECT_TRUE(m.empty());
  EXPECT_TRUE(m.candidates().empty());
  EXPECT_GT(m.newPointId(), before);
}

TEST(Map, OverlappingKeyframesAreThoseWithAVisibleKeyPointClosestFirst) {
  const auto cam = smallCamera();
  map::Map m;
  for (int i = 0; i < 4; ++i) {
    auto p = std::make_shared<map::MapPoint>();
    p->position_world = Vec3(0, 0, 10 + 5.0 * i);
    m.addKeyframe(observingFrame(i, SE3(SO3(), Vec3(0, 0, 3.0 * i)), p, cam));
  }
  // A view at z = 7 looking forward sees every point (z 10..25): all four keyframes overlap,
  // the three closest are kept, nearest first.
  auto view = std::make_shared<map::Frame>(9, 9, cam, cv::Mat(240, 320, CV_8UC1, cv::Scalar(0)), 1);
  view->setPose(SE3(SO3(), Vec3(0, 0, 7)).inverse());
  const auto close = m.overlappingKeyframes(*view, 3);
  ASSERT_EQ(close.size(), 3u);
  EXPECT_EQ(close[0]->id(), 2);  // centre z 6: 1 m away
  EXPECT_EQ(close[1]->id(), 3);  // centre z 9: 2 m away
  EXPECT_EQ(close[2]->id(), 1);
  // Looking backwards nothing is visible.
  view->setPose(SE3(SO3::exp(Vec3(0, M_PI, 0)), Vec3(0, 0, 7)).inverse());
  EXPECT_TRUE(m.overlappingKeyframes(*view, 3).empty());
}

TEST(Map, AKeyframeWhoseKeyPointsDiedChoosesNewOnesAndStillOverlaps) {
  // A keyframe with points spread over its image; all of its key points' points die (failed
  // reprojections, BA outliers). Its other points are still in view, so it still overlaps.
  const auto cam = smallCamera();
  auto kf = std::make_shared<map::Frame>(0, 0, cam, cv::Mat(240, 320, CV_8UC1, cv::Scalar(0)), 1);
  for (int v = 30; v < 240; v += 60)
    for (int u = 30; u < 320; u += 60) {
      map::Feature& f = kf->addFeature(Vec2(u, v), 0, 1);
      f.point = std::make_shared<map::MapPoint>();
      f.point->position_world = f.bearing * 10.0;
    }
  map::Map m;
  m.addKeyframe(kf);
  const std::vector<int> first = kf->keyPoints();
  ASSERT_EQ(first.size(), 5u);
  for (int i : first) kf->features()[size_t(i)].point->type = map::PointType::Deleted;
  auto view = std::make_shared<map::Frame>(1, 1, cam, cv::Mat(240, 320, CV_8UC1, cv::Scalar(0)), 1);
  view->setPose(SE3(SO3(), Vec3(0.2, 0, 0.5)).inverse());
  ASSERT_EQ(m.overlappingKeyframes(*view, 3).size(), 1u);
  for (int i : kf->keyPoints()) {
    EXPECT_EQ(std::count(first.begin(), first.end(), i), 0) << "a dead key point was kept";
    EXPECT_NE(kf->features()[size_t(i)].point->type, map::PointType::Deleted);
  }
}

TEST(Map, APromotedCandidateStartsWithAFreshFailureCount) {
  // SVO's addCandidatePointToFrame: the candidate's failures before a keyframe observed it do
  // not count against the map point it becomes.
  const auto cam = smallCamera();
  auto p = std::make_shared<map::MapPoint>();
  p->position_world = Vec3(0.3, 0.1, 9);
  p->type = map::PointType::Candidate;
  for (int i = 0; i < 20; ++i) p->recordFailure();
  ASSERT_EQ(p->type, map::PointType::Candidate);
  map::Map m;
  m.addKeyframe(observingFrame(0, SE3(), p, cam));
  EXPECT_EQ(p->type, map::PointType::Unknown);
  EXPECT_EQ(p->n_failed_reproj, 0);
  for (int i = 0; i < 15; ++i) p->recordFailure();
  EXPECT_EQ(p->type, map::PointType::Unknown) << "15 failures as a map point are allowed";
}

TEST(Reprojector, ACandidateIsTriedOncePerFrameAndLosesThreeWhenOutOfView) {
  // A keyframe with a map point and two candidates anchored in it as the depth filter anchors
  // them (a feature of the keyframe pointing at the candidate). The current camera looks at
  // them from the side, 90 degrees from the keyframe's view, where no reference view is close
  // enough (60 degrees) and every match fails: each point in view must be tried once and record
  // one failure, the candidate out of view three (SVO).
  const auto cam = smallCamera();
  auto kf = std::make_shared<map::Frame>(0, 0, cam, cv::Mat(240, 320, CV_8UC1, cv::Scalar(0)), 1);
  const auto addPoint = [&](const Vec2& px, double distance, map::PointType type) {
    map::Feature& f = kf->addFeature(px, 0, 1);
    f.point = std::make_shared<map::MapPoint>();
    f.point->position_world = f.bearing * distance;
    f.point->type = type;
    if (type == map::PointType::Candidate) f.point->observations.push_back({kf.get(), int(kf->features().size()) - 1});
    return f.point;
  };
  const auto point = addPoint(Vec2(160, 120), 10, map::PointType::Unknown);
  map::Map m;
  m.addKeyframe(kf);
  const auto seen = addPoint(Vec2(200, 120), 10, map::PointType::Candidate);
  const auto unseen = addPoint(Vec2(160, 120), 30, map::PointType::Candidate);
  m.candidates() = {seen, unseen};
  // At (10, 0, 10) looking along -x: the points at 10 m are ahead, the one at 30 m off to the side.
  auto frame = std::make_shared<map::Frame>(1, 1, cam, cv::Mat(240, 320, CV_8UC1, cv::Scalar(0)), 1);
  frame->setPose(SE3(SO3::exp(Vec3(0, -M_PI / 2, 0)), Vec3(10, 0, 10)).inverse());
  ASSERT_TRUE(cam->isInFrame(cam->project(frame->T_cam_world() * seen->position_world), 8));
  ASSERT_FALSE(cam->isInFrame(cam->project(frame->T_cam_world() * unseen->position_world), 8));
  const auto result = tracking::Reprojector(320, 240).reprojectMap(*frame, m);
  EXPECT_EQ(result.overlapping_keyframes, 1);
  EXPECT_EQ(result.matches, 0);
  EXPECT_EQ(result.trials, 2) << "the map point and the candidate in view, once each";
  EXPECT_EQ(point->n_failed_reproj, 1);
  EXPECT_EQ(seen->n_failed_reproj, 1);
  EXPECT_EQ(unseen->n_failed_reproj, 3);
  // A second attempt on the same frame (relocalisation tracks a frame twice: the closest
  // keyframe's alignment, then the depth-prior recovery) tries the map point again (it was
  // once skipped as already projected for this frame), but the frame charges it only once.
  const auto again = tracking::Reprojector(320, 240).reprojectMap(*frame, m);
  EXPECT_EQ(again.trials, 2);
  EXPECT_EQ(point->n_failed_reproj, 1);
  EXPECT_EQ(seen->n_failed_reproj, 1);
  EXPECT_EQ(unseen->n_failed_reproj, 3);
  // The next frame, at the same pose, is another look: charged again.
  auto next = std::make_shared<map::Frame>(2, 2, cam, cv::Mat(240, 320, CV_8UC1, cv::Scalar(0)), 1);
  next->setPose(frame->T_cam_world());
  tracking::Reprojector(320, 240).reprojectMap(*next, m);
  EXPECT_EQ(point->n_failed_reproj, 2);
  EXPECT_EQ(seen->n_failed_reproj, 2);
  EXPECT_EQ(unseen->n_failed_reproj, 6);
}

TEST(Reprojector, ACandidateThatTheLastKeyframePromotedIsAMapPointToTheNextFrame) {
  // Two candidates anchored in keyframe 0; keyframe 1 observes both, which promotes them (they
  // stay in the map's list until the next reprojection prunes it). To the next frame they are
  // map points: the one in view is tried once (through keyframe 1), the one out of view is not
  // charged a candidate's three failures.
  const auto cam = smallCamera();
  auto kf0 = std::make_shared<map::Frame>(0, 0, cam, cv::Mat(240, 320, CV_8UC1, cv::Scalar(0)), 1);
  map::Map m;
  m.addKeyframe(kf0);
  const auto candidate = [&](const Vec3& xyz) {
    map::Feature& f = kf0->addFeature(cam->project(xyz), 0, 1);
    f.point = std::make_shared<map::MapPoint>();
    f.point->position_world = xyz;
    f.point->type = map::PointType::Candidate;
    f.point->observations.push_back({kf0.get(), int(kf0->features().size()) - 1});
    m.candidates().push_back(f.point);
    return f.point;
  };
  const auto centre = candidate(Vec3(0, 0, 10)), side = candidate(Vec3(-3, 0, 10));
  auto kf1 = std::make_shared<map::Frame>(1, 1, cam, cv::Mat(240, 320, CV_8UC1, cv::Scalar(0)), 1);
  kf1->setPose(SE3(SO3(), Vec3(0, 0, 0.5)).inverse());
  for (const auto& p : {centre, side}) kf1->addFeature(cam->project(kf1->T_cam_world() * p->position_world), 0, 1).point = p;
  m.addKeyframe(kf1);
  ASSERT_EQ(centre->type, map::PointType::Unknown);
  ASSERT_EQ(m.candidates().size(), 2u) << "promoted, not yet pruned";
  // Turned towards +x: `centre` stays in view, `side` (3 m to the left) leaves it. Blank images:
  // every match fails.
  auto frame = std::make_shared<map::Frame>(2, 2, cam, cv::Mat(240, 320, CV_8UC1, cv::Scalar(0)), 1);
  frame->setPose(SE3(SO3::exp(Vec3(0, 0.3, 0)), Vec3(0, 0, 1)).inverse());
  ASSERT_TRUE(cam->isInFrame(cam->project(frame->T_cam_world() * centre->position_world), 8));
  ASSERT_FALSE(cam->isInFrame(cam->project(frame->T_cam_world() * side->position_world), 8));
  const auto result = tracking::Reprojector(320, 240).reprojectMap(*frame, m);
  EXPECT_EQ(result.trials, 1) << "the promoted point in view, once";
  EXPECT_EQ(centre->n_failed_reproj, 1);
  EXPECT_EQ(side->n_failed_reproj, 0) << "a map point out of view is not charged";
  EXPECT_TRUE(m.candidates().empty());
}

// Blurred noise: every 8x8 patch has texture, so feature alignment matches any point at its
// own pixel when the current frame repeats the keyframe's view.
cv::Mat texturedImage() {
  cv::Mat noise(240, 320, CV_8UC1), image;
  cv::RNG rng(3);
  rng.fill(noise, cv::RNG::UNIFORM, 0, 256);
  cv::GaussianBlur(noise, image, cv::Size(0, 0), 1.5);
  cv::normalize(image, image, 20, 235, cv::NORM_MINMAX);
  return image;
}

// A keyframe at the origin with points at `pixels`, 10 m deep, of the given type. Map points
// are observed by the keyframe; candidates are anchored as the depth filter anchors them (a
// feature of the keyframe added after it joined the map) and listed as the map's candidates.
std::vector<std::shared_ptr<map::MapPoint>> addKeyframeWithPoints(
    map::Map& m, int id, const cv::Mat& image, const std::vector<Vec2>& pixels,
    const std::vector<map::PointType>& types) {
  auto kf = std::make_shared<map::Frame>(id, id, smallCamera(), image, 3);
  std::vector<std::shared_ptr<map::MapPoint>> points(pixels.size());
  const auto add = [&](size_t i) {
    map::Feature& f = kf->addFeature(pixels[i], 0, 1);
    f.point = points[i] = std::make_shared<map::MapPoint>();
    f.point->position_world = f.bearing * (10.0 / f.bearing.z());
  };
  for (size_t i = 0; i < pixels.size(); ++i)
    if (types[i] != map::PointType::Candidate) add(i);
  m.addKeyframe(kf);
  for (size_t i = 0; i < pixels.size(); ++i) {
    if (types[i] == map::PointType::Candidate) {
      add(i);
      points[i]->observations.push_back({kf.get(), int(kf->features().size()) - 1});
      m.candidates().push_back(points[i]);
    }
    points[i]->type = types[i];
  }
  return points;
}

TEST(Reprojector, TriesTheBestPointOfACellFirstAndMatchesOneAPerCell) {
  // One cell (30..60 px) holds three matchable points of different types: SVO tries good before
  // unknown before candidate and stops at the first match.
  const cv::Mat image = texturedImage();
  using T = map::PointType;
  for (const bool with_good : {true, false}) {
    map::Map m;
    // With a good point: candidate, good, unknown; without: candidate, unknown, candidate.
    const auto pts = addKeyframeWithPoints(m, 0, image, {{40, 52}, {55, 35}, {34, 44}},
                                           {T::Candidate, with_good ? T::Good : T::Unknown,
                                            with_good ? T::Unknown : T::Candidate});
    auto frame = std::make_shared<map::Frame>(1, 1, smallCamera(), image, 3);
    const auto r = tracking::Reprojector(320, 240).reprojectMap(*frame, m);
    ASSERT_EQ(r.matches, 1);
    EXPECT_EQ(r.trials, 1) << "the first point tried matches";
    EXPECT_EQ(frame->features().back().point, pts[1]) << (with_good ? "the good point" : "the unknown point");
    EXPECT_LT((frame->features().back().px - Vec2(55, 35)).norm(), 0.1);
  }
}

TEST(Reprojector, SearchesTwentyOverlappingKeyframesAndStopsAtMaxFeatures) {
  // 24 keyframes, each holding points in 2 cells of its own (48 of the 54 cells away from the
  // image border of the 11 x 8 grid): CNN-SVO's max_n_kfs 20 brings the points of 20 of them,
  // one match per cell; max_fts caps the matches.
  const cv::Mat image = texturedImage();
  map::Map m;
  for (int k = 0; k < 24; ++k) {
    std::vector<Vec2> px;
    for (int j = 0; j < 2; ++j) {
      const int inner = 2 * k + j;  // columns 1..9, rows 1..6
      px.emplace_back(30 * (1 + inner % 9) + 15, 30 * (1 + inner / 9) + 15);
    }
    addKeyframeWithPoints(m, k, image, px, {map::PointType::Unknown, map::PointType::Unknown});
  }
  auto frame = std::make_shared<map::Frame>(100, 100, smallCamera(), image, 3);
  const auto all = tracking::Reprojector(320, 240).reprojectMap(*frame, m);
  EXPECT_EQ(all.overlapping_keyframes, 20);
  EXPECT_EQ(all.matches, 40);
  EXPECT_EQ(all.trials, 40);
  tracking::ReprojectorOptions capped;
  capped.max_features = 25;
  auto again = std::make_shared<map::Frame>(101, 101, smallCamera(), image, 3);
  const auto some = tracking::Reprojector(320, 240, capped).reprojectMap(*again, m);
  EXPECT_EQ(some.matches, 25);
  EXPECT_EQ(int(again->features().size()), 25);
}

TEST(Reprojector, APointProjectedWithinEightPixelsOfTheBorderIsNotTried) {
  // SVO projects with an 8 px border. The current camera stands 1.1 m right of the keyframe;
  // at 10 m and fx 300 the image moves 33 px left, so the keyframe's points at x = 40 and 42
  // land at x = 7 and 9 (in cells of their own). Both would match (the matcher needs 5 px);
  // only the one 9 px in is tried.
  const cv::Mat image = texturedImage();
  map::Map m;
  const auto pts = addKeyframeWithPoints(m, 0, image, {{40, 100}, {42, 160}, {160, 120}},
                                         {map::PointType::Unknown, map::PointType::Unknown, map::PointType::Unknown});
  cv::Mat shifted(image.size(), image.type(), cv::Scalar(0));
  image(cv::Rect(33, 0, 320 - 33, 240)).copyTo(shifted(cv::Rect(0, 0, 320 - 33, 240)));
  auto frame = std::make_shared<map::Frame>(1, 1, smallCamera(), shifted, 3);
  frame->setPose(SE3(SO3(), Vec3(1.1, 0, 0)).inverse());
  const auto at = [&](int i) { return frame->camera().project(frame->T_cam_world() * pts[size_t(i)]->position_world); };
  ASSERT_NEAR(at(0).x(), 7.0, 1e-9);
  ASSERT_NEAR(at(1).x(), 9.0, 1e-9);
  const auto r = tracking::Reprojector(320, 240).reprojectMap(*frame, m);
  EXPECT_EQ(r.trials, 2) << "the point 9 px in and the central one";
  EXPECT_EQ(r.matches, 2);
  EXPECT_EQ(pts[0]->n_failed_reproj, 0) << "not tried, so not failed";
  for (const auto& f : frame->features()) EXPECT_NE(f.point, pts[0]);
  tracking::ReprojectorOptions narrow;
  narrow.border_px = 7;
  auto again = std::make_shared<map::Frame>(2, 2, smallCamera(), shifted, 3);
  again->setPose(frame->T_cam_world());
  EXPECT_EQ(tracking::Reprojector(320, 240, narrow).reprojectMap(*again, m).matches, 3)
      << "with a 7 px border the point 7 px in is inside and matches";
}

TEST(MapPoint, QualityBookkeepingPromotesAndDeletes) {
  map::MapPoint p;
  for (int i = 0; i < 10; ++i) p.recordMatch();
  EXPECT_EQ(p.type, map::PointType::Unknown);
  p.recordMatch();
  EXPECT_EQ(p.type, map::PointType::Good) << "more than 10 successes";
  map::MapPoint q;
  for (int i = 0; i < 15; ++i) q.recordFailure();
  EXPECT_EQ(q.type, map::PointType::Unknown);
  q.recordFailure();
  EXPECT_EQ(q.type, map::PointType::Deleted) << "more than 15 failures";
  map::MapPoint c;
  c.type = map::PointType::Candidate;
  for (int i = 0; i < 30; ++i) c.recordFailure();
  EXPECT_EQ(c.type, map::PointType::Candidate);
  c.recordFailure();
  EXPECT_EQ(c.type, map::PointType::Deleted);
}

TEST(MapPoint, AFrameTrackedTwiceCountsItsLastAttemptOnly) {
  // Relocalisation tracks a frame twice; the frame is one look at the point, and the attempt
  // accepted (the later one) is what counts.
  map::MapPoint p;
  p.recordReprojection(7, false);
  p.recordReprojection(7, true);
  EXPECT_EQ(p.n_failed_reproj, 0);
  EXPECT_EQ(p.n_succeeded_reproj, 1);
  p.recordReprojection(7, false);
  EXPECT_EQ(p.n_failed_reproj, 1);
  EXPECT_EQ(p.n_succeeded_reproj, 0);
  p.recordReprojection(8, false, 3);  // the next frame: another look (a candidate out of view)
  EXPECT_EQ(p.n_failed_reproj, 4);
  p.recordReprojection(8, true);
  EXPECT_EQ(p.n_failed_reproj, 1);
  EXPECT_EQ(p.n_succeeded_reproj, 1);
  // A promotion by the replaced attempt goes with its count: the eleventh match makes the point
  // good, and the frame's accepted attempt, a failure, leaves it unknown with ten.
  map::MapPoint q;
  for (int frame = 0; frame < 10; ++frame) q.recordReprojection(frame, true);
  q.recordReprojection(10, true);
  ASSERT_EQ(q.type, map::PointType::Good);
  q.recordReprojection(10, false);
  EXPECT_EQ(q.type, map::PointType::Unknown);
  EXPECT_EQ(q.n_succeeded_reproj, 10);
  EXPECT_EQ(q.n_failed_reproj, 1);
  q.recordReprojection(10, true);
  EXPECT_EQ(q.type, map::PointType::Good) << "the match again";
  // A type changed by someone else between the attempts stays (here: a BA outlier).
  q.type = map::PointType::Deleted;
  q.recordReprojection(10, false);
  EXPECT_EQ(q.type, map::PointType::Deleted);
  // A point the replaced attempt deleted stays deleted: the reprojector has let go of it.
  map::MapPoint r;
  r.recordReprojection(0, false, 16);
  ASSERT_EQ(r.type, map::PointType::Deleted) << "more than 15 failures";
  r.recordReprojection(0, true);
  EXPECT_EQ(r.type, map::PointType::Deleted);
  EXPECT_EQ(r.n_failed_reproj, 0);
}

// ---------------------------------------------------------------- structure, quality

TEST(StructureOptimization, MovesAPerturbedPointBackOntoItsExactObservations) {
  const auto cam = smallCamera();
  auto p = std::make_shared<map::MapPoint>();
  const Vec3 truth(1.0, -0.5, 12);
  p->position_world = truth;
  map::Map m;
  std::vector<std::shared_ptr<map::Frame>> kfs;
  for (int i = 0; i < 3; ++i) {
    kfs.push_back(observingFrame(i, SE3(SO3::exp(Vec3(0, 0.02 * i, 0)), Vec3(0.8 * i, 0, 0.5 * i)), p, cam));
    m.addKeyframe(kfs.back());
  }
  p->position_world = truth + Vec3(0.2, -0.1, 0.8);
  const int iterations = tracking::optimizePoint(*p, 10);
  EXPECT_GT(iterations, 0);
  EXPECT_LT((p->position_world - truth).norm(), 1e-6);
  // One observation cannot fix a point: left alone.
  auto lone = std::make_shared<map::MapPoint>();
  lone->position_world = Vec3(0, 0, 5);
  m.addKeyframe(observingFrame(7, SE3(), lone, cam));
  lone->position_world = Vec3(0.1, 0, 5);
  EXPECT_EQ(tracking::optimizePoint(*lone, 10), 0);
  EXPECT_EQ(lone->position_world, Vec3(0.1, 0, 5));
}

// Sum of squared unit-plane errors of a point over its observations (structure optimisation's
// cost, computed here independently).
double observationError(const map::MapPoint& p) {
  double chi2 = 0;
  for (const map::Observation& o : p.observations) {
    const map::Feature& f = o.keyframe->features()[size_t(o.feature)];
    const Vec3 c = o.keyframe->T_cam_world() * p.position_world;
    chi2 += (f.bearing.head<2>() / f.bearing.z() - c.head<2>() / c.z()).squaredNorm();
  }
  return chi2;
}

TEST(StructureOptimization, NeverLeavesAPointWithAHigherErrorThanItHad) {
  // Short baselines, observations of three different points (inconsistent), starts metres off
  // in depth: Gauss-Newton overshoots on such points, and a step that raises the error must be
  // rolled back, not kept.
  const auto cam = smallCamera();
  std::mt19937 rng(11);
  std::uniform_real_distribution<double> jitter(-0.6, 0.6), start(-6.0, 6.0);
  int moved = 0;
  for (int trial = 0; trial < 60; ++trial) {
    map::Map m;
    auto p = std::make_shared<map::MapPoint>();
    std::vector<std::shared_ptr<map::Frame>> kfs;
    for (int i = 0; i < 3; ++i) {
      p->position_world = Vec3(1.0 + jitter(rng), -0.3 + jitter(rng), 9.0 + jitter(rng));
      kfs.push_back(observingFrame(100 * trial + i, SE3(SO3(), Vec3(0.15 * i, 0, 0.1 * i)), p, cam));
      m.addKeyframe(kfs.back());
    }
    p->position_world = Vec3(1.0, -0.3, 9.0 + start(rng));
    const double before = observationError(*p);
    if (tracking::optimizePoint(*p, 10) > 0) ++moved;
    EXPECT_LE(observationError(*p), before) << "trial " << trial;
  }
  EXPECT_GT(moved, 30);  // the test is about points that move
}

TEST(StructureOptimization, NeverMovesAPointBehindACameraThatObservesIt) {
  // Two keyframes a metre apart whose rays diverge (the left one sees the point 0.1 to the left,
  // the right one 0.1 to the right): their errors on the unit plane vanish at the mirror image
  // behind both cameras, (0.5, 0, -5), where a projection through a negative depth lands on the
  // observation too. From 200 random starts in front, Gauss-Newton once ended 26 behind the
  // cameras. The point must stay in front of its cameras, and one already behind a camera is
  // left where it is (its errors mean nothing there).
  const auto cam = smallCamera();
  std::mt19937 rng(5);
  std::uniform_real_distribution<double> x(-3, 3), y(-1, 1), depth(0.02, 30);
  int crossed = 0;
  for (int trial = 0; trial < 200; ++trial) {
    map::Map m;
    auto p = std::make_shared<map::MapPoint>();
    p->position_world = Vec3(-1.0, 0, 10);
    m.addKeyframe(observingFrame(0, SE3(), p, cam));
    p->position_world = Vec3(2.0, 0, 10);
    m.addKeyframe(observingFrame(1, SE3(SO3(), Vec3(1, 0, 0)), p, cam));
    p->position_world = Vec3(x(rng), y(rng), depth(rng));
    tracking::optimizePoint(*p, 10);
    crossed += p->position_world.z() <= 0;
  }
  EXPECT_EQ(crossed, 0);
  map::Map m;
  auto p = std::make_shared<map::MapPoint>();
  p->position_world = Vec3(0.2, 0, 10);
  m.addKeyframe(observingFrame(0, SE3(), p, cam));
  m.addKeyframe(observingFrame(1, SE3(SO3(), Vec3(1, 0, 0)), p, cam));
  m.addKeyframe(observingFrame(2, SE3(SO3(), Vec3(0, 0, 12)), p, cam));  // ahead of the point
  p->position_world = Vec3(0.3, 0.1, 10);
  EXPECT_EQ(tracking::optimizePoint(*p, 10), 0);
  EXPECT_EQ(p->position_world, Vec3(0.3, 0.1, 10));
}

TEST(StructureOptimization, RefinesThePointsRefinedLongestAgoFirst) {
  // 30 points, each seen by two keyframes and the current frame, stamped with the frame they
  // were last refined in; max_points 20 takes the 20 oldest stamps and gives them this frame's.
  const auto cam = smallCamera();
  map::Map m;
  std::vector<std::shared_ptr<map::MapPoint>> points;
  auto current = std::make_shared<map::Frame>(99, 99, cam, cv::Mat(240, 320, CV_8UC1, cv::Scalar(0)), 1);
  std::vector<std::shared_ptr<map::Frame>> kfs;
  for (int k = 0; k < 30; ++k) {
    auto p = std::make_shared<map::MapPoint>();
    p->position_world = Vec3(0.1 * (k % 6) - 0.3, 0.1 * (k / 6) - 0.2, 8.0);
    p->last_structure_optim_frame = (k * 7) % 30;  // a permutation of 0..29
    for (int i = 0; i < 2; ++i) {
      kfs.push_back(observingFrame(1000 + 2 * k + i, SE3(SO3(), Vec3(0.3 * i, 0, 0)), p, cam));
      m.addKeyframe(kfs.back());
    }
    current->addFeature(cam->project(current->T_cam_world() * p->position_world), 0, 1).point = p;
    points.push_back(p);
  }
  EXPECT_EQ(tracking::optimizeStructure(*current), 20);
  for (const auto& p : points) {
    const int old_stamp = int((std::find(points.begin(), points.end(), p) - points.begin()) * 7 % 30);
    EXPECT_EQ(p->last_structure_optim_frame, old_stamp < 20 ? 99 : old_stamp) << old_stamp;
  }
}

TEST(TrackingQuality, TooFewOrASuddenDropIsInsufficient) {
  const tracking::TrackingQualityOptions o{50, 40, 120};
  using Q = tracking::TrackingQuality;
  EXPECT_EQ(tracking::trackingQuality(49, 60, o), Q::Insufficient);
  EXPECT_EQ(tracking::trackingQuality(80, 120, o), Q::Good);          // dropped 40
  EXPECT_EQ(tracking::trackingQuality(79, 120, o), Q::Insufficient);  // dropped 41
  EXPECT_EQ(tracking::trackingQuality(81, 400, o), Q::Good) << "the last count is capped at max_fts";
}

// ---------------------------------------------------------------- parameters

TEST(VoParameters, CnnSvoIsTheDefaultAndVoKittiYamlReadsBackTheSameValues) {
  const config::VoParameters d = config::cnnSvoParameters();
  EXPECT_EQ(d.max_fts, 200);
  EXPECT_DOUBLE_EQ(d.kfselect_mindist, 0.01);
  EXPECT_EQ(d.min_num_features_kf, 100);
  EXPECT_TRUE(d.use_motion_model);
  const config::VoParameters s = config::svoParameters();
  EXPECT_EQ(s.max_fts, 120);
  EXPECT_DOUBLE_EQ(s.kfselect_mindist, 0.12);
  EXPECT_FALSE(s.use_motion_model);
  const std::string file = std::string(CNNSVO_DATA_DIR) + "/calib/vo_kitti.yaml";
  if (!std::ifstream(file)) GTEST_SKIP() << file << " not present";
  std::vector<std::string> warnings;
  const config::VoParameters k = config::loadVoParameters(file, s, warnings);
  EXPECT_EQ(k.max_fts, 200);
  EXPECT_EQ(k.grid_size, 30);
  EXPECT_EQ(k.n_pyr_levels, 4);
  EXPECT_EQ(k.quality_max_drop_fts, 150);
  EXPECT_DOUBLE_EQ(k.kfselect_mindist, 0.01);
  EXPECT_TRUE(k.use_motion_model);
  EXPECT_EQ(k.init_min_tracked, 120);
  EXPECT_EQ(k.sparse_img_align_iter, 10);
  EXPECT_EQ(k.max_n_kfs, 0);
  // sequence_path, image_folder, trace_dir and the three marker scales: known, unused.
  EXPECT_EQ(warnings.size(), 6u);
  for (const auto& w : warnings) EXPECT_NE(w.find("not used"), std::string::npos) << w;
}

TEST(VoParameters, EveryKeySetsItsOwnField) {
  // Each key of the file to a value no default has: a key wired to another field leaves one of
  // these at its default.
  cnnsvo::test::TempDir dir;
  const std::string file = dir.write(
      "p.yaml",
      "grid_size: 25\nn_pyr_levels: 5\nfast_threshold: 21\ntriang_min_corner_score: 22.5\nmax_fts: 230\n"
      "klt_max_level: 5\nklt_min_level: 1\nsparse_img_align_iter: 23\nsparse_img_align_plane_patches: true\n"
      "reproj_max_n_kfs: 24\nreproj_thresh: 2.5\nsubpix_n_iter: 26\nposeoptim_thresh: 2.7\n"
      "poseoptim_num_iter: 28\nstructureoptim_max_pts: 29\nstructureoptim_num_iter: 31\nquality_min_fts: 32\n"
      "quality_max_drop_fts: 33\nmin_num_features_kf: 34\nkfselect_mindist: 0.035\nuse_motion_model: false\n"
      "max_n_kfs: 36\ncore_n_kfs: 37\ncore_n_kfs_df: 38\nloba_num_iter: 39\nloba_thresh: 4.1\n"
      "loba_robust_huber_width: 4.2\ninit_min_disparity: 43.5\ninit_min_tracked: 44\ninit_min_inliers: 45\n"
      "map_scale: 4.6\nseed_convergence_sigma2_thresh: 47.5\nseed_convergence_relative: all\n"
      "seed_convergence_relative_thresh: 26.5\nseed_max_n_kfs: 48\n");
  std::vector<std::string> warnings;
  const config::VoParameters p = config::loadVoParameters(file, config::cnnSvoParameters(), warnings);
  EXPECT_TRUE(warnings.empty());
  EXPECT_EQ(p.grid_size, 25);
  EXPECT_EQ(p.n_pyr_levels, 5);
  EXPECT_EQ(p.fast_threshold, 21);
  EXPECT_EQ(p.triang_min_corner_score, 22.5);
  EXPECT_EQ(p.max_fts, 230);
  EXPECT_EQ(p.klt_max_level, 5);
  EXPECT_EQ(p.klt_min_level, 1);
  EXPECT_EQ(p.sparse_img_align_iter, 23);
  EXPECT_TRUE(p.sparse_img_align_plane_patches);
  EXPECT_EQ(p.reproj_max_n_kfs, 24);
  EXPECT_EQ(p.reproj_thresh, 2.5);
  EXPECT_EQ(p.subpix_n_iter, 26);
  EXPECT_EQ(p.poseoptim_thresh, 2.7);
  EXPECT_EQ(p.poseoptim_num_iter, 28);
  EXPECT_EQ(p.structureoptim_max_pts, 29);
  EXPECT_EQ(p.structureoptim_num_iter, 31);
  EXPECT_EQ(p.quality_min_fts, 32);
  EXPECT_EQ(p.quality_max_drop_fts, 33);
  EXPECT_EQ(p.min_num_features_kf, 34);
  EXPECT_EQ(p.kfselect_mindist, 0.035);
  EXPECT_FALSE(p.use_motion_model);
  EXPECT_EQ(p.max_n_kfs, 36);
  EXPECT_EQ(p.core_n_kfs, 37);
  EXPECT_EQ(p.core_n_kfs_df, 38);
  EXPECT_EQ(p.loba_num_iter, 39);
  EXPECT_EQ(p.loba_thresh, 4.1);
  EXPECT_EQ(p.loba_robust_huber_width, 4.2);
  EXPECT_EQ(p.init_min_disparity, 43.5);
  EXPECT_EQ(p.init_min_tracked, 44);
  EXPECT_EQ(p.init_min_inliers, 45);
  EXPECT_EQ(p.map_scale, 4.6);
  EXPECT_EQ(p.seed_convergence_sigma2_thresh, 47.5);
  EXPECT_EQ(p.seed_convergence_relative, "all");
  EXPECT_EQ(p.seed_convergence_relative_thresh, 26.5);
  EXPECT_EQ(p.seed_max_n_kfs, 48);
}

TEST(VoParameters, SvosSetIsRpgSvosDefaultsWhereCnnSvoChangedThem) {
  // Reference section 1.2's table, SVO 1.0's column, for every value CNN-SVO's vo_kitti.yaml
  // changed; the rest are shared.
  const config::VoParameters s = config::svoParameters(), c = config::cnnSvoParameters();
  EXPECT_EQ(s.n_pyr_levels, 3);
  EXPECT_EQ(s.triang_min_corner_score, 20);
  EXPECT_EQ(s.max_fts, 120);
  EXPECT_EQ(s.sparse_img_align_iter, 30);
  EXPECT_EQ(s.reproj_max_n_kfs, 10);
  EXPECT_EQ(s.structureoptim_num_iter, 5);
  EXPECT_EQ(s.quality_max_drop_fts, 40);
  EXPECT_EQ(s.min_num_features_kf, 0);
  EXPECT_EQ(s.kfselect_mindist, 0.12);
  EXPECT_FALSE(s.use_motion_model);
  EXPECT_EQ(s.max_n_kfs, 10);
  EXPECT_EQ(s.core_n_kfs, 3);
  EXPECT_EQ(s.loba_num_iter, 0);
  EXPECT_EQ(s.init_min_disparity, 50);
  EXPECT_EQ(s.init_min_tracked, 50);
  EXPECT_EQ(s.seed_convergence_sigma2_thresh, 200);
  // Both hold every seed to sigma < z_range / threshold; the relative test is an option.
  EXPECT_EQ(s.seed_convergence_relative, "none");
  EXPECT_EQ(c.seed_convergence_relative, "none");
  EXPECT_EQ(c.seed_convergence_relative_thresh, 25);
  for (const auto& [a, b, key] : {std::tuple{s.grid_size, c.grid_size, "grid_size"},
                                  {s.fast_threshold, c.fast_threshold, "fast_threshold"},
                                  {s.klt_max_level, c.klt_max_level, "klt_max_level"},
                                  {s.klt_min_level, c.klt_min_level, "klt_min_level"},
                                  {s.subpix_n_iter, c.subpix_n_iter, "subpix_n_iter"},
                                  {s.poseoptim_num_iter, c.poseoptim_num_iter, "poseoptim_num_iter"},
                                  {s.structureoptim_max_pts, c.structureoptim_max_pts, "structureoptim_max_pts"},
                                  {s.quality_min_fts, c.quality_min_fts, "quality_min_fts"},
                                  {s.init_min_inliers, c.init_min_inliers, "init_min_inliers"},
                                  {s.seed_max_n_kfs, c.seed_max_n_kfs, "seed_max_n_kfs"}})
    EXPECT_EQ(a, b) << key;
  EXPECT_EQ(s.poseoptim_thresh, c.poseoptim_thresh);
  EXPECT_EQ(s.loba_thresh, c.loba_thresh);
  EXPECT_EQ(s.map_scale, c.map_scale);
}

TEST(VoParameters, TheTrackersOwnThresholdsAreTheReferences) {
  // Thresholds that are not rpg_svo parameters but constants of its code (reference section
  // 2): relocalisation needs more than 30 aligned features, pose optimisation 20 observations,
  // the first frame 100 features; the reprojector projects with an 8 px border over 20
  // overlapping keyframes (CNN-SVO's max_n_kfs) and takes max_fts matches.
  const tracking::FrameHandlerOptions fh;
  EXPECT_EQ(fh.relocalization_min_tracked, 30);
  EXPECT_EQ(fh.pose_min_observations, 20);
  EXPECT_EQ(fh.first_frame_min_features, 100);
  const tracking::ReprojectorOptions rp;
  EXPECT_EQ(rp.border_px, 8);
  EXPECT_EQ(rp.max_keyframes, 20);
  EXPECT_EQ(rp.max_features, config::cnnSvoParameters().max_fts);
  EXPECT_EQ(rp.cell_size, config::cnnSvoParameters().grid_size);
}

TEST(VoParameters, UnknownKeysAreErrorsWithTheNearestNameAndBadValuesNameTheKey) {
  cnnsvo::test::TempDir dir;
  const auto write = [&](const std::string& text) {
    std::ofstream(dir.path() / "p.yaml") << text;
    return (dir.path() / "p.yaml").string();
  };
  std::vector<std::string> warnings;
  const auto p = config::loadVoParameters(
      write("max_fts: 150\nsparse_img_align_plane_patches: true\ntrace_dir: /tmp\n"),
      config::cnnSvoParameters(), warnings);
  EXPECT_EQ(p.max_fts, 150);
  EXPECT_TRUE(p.sparse_img_align_plane_patches);
  EXPECT_FALSE(config::cnnSvoParameters().sparse_img_align_plane_patches);
  ASSERT_EQ(warnings.size(), 1u) << "rpg_svo's keys this system does not use are named";
  EXPECT_NE(warnings[0].find("trace_dir is not used"), std::string::npos);
  // A misspelt key would leave the default the user meant to change: an error naming the
  // nearest known name.
  const auto errorOf = [&](const std::string& text) {
    try {
      config::loadVoParameters(write(text), config::cnnSvoParameters(), warnings);
    } catch (const InputError& e) {
      return std::string(e.what());
    }
    return std::string("(accepted)");
  };
  EXPECT_NE(errorOf("max_fts: 150\nmax_n_kf: 10\n").find("max_n_kf: expected a known parameter (did you mean max_n_kfs?)"),
            std::string::npos) << errorOf("max_n_kf: 10\n");
  EXPECT_NE(errorOf("frobnicate: 1\n").find("frobnicate: expected a known parameter"), std::string::npos);
  EXPECT_NE(errorOf("max_fts: 150\nmax_fts: 160\n").find("appears twice"), std::string::npos);
  EXPECT_NE(errorOf("? [a, b]\n: 1\n").find("a parameter name"), std::string::npos) << errorOf("? [a, b]\n: 1\n");
  // Combinations that cannot track: more matches needed than a frame may track; a keyframe
  // threshold every frame meets.
  EXPECT_NE(errorOf("max_fts: 40\n").find("quality_min_fts"), std::string::npos);
  EXPECT_NE(errorOf("max_fts: 100\n").find("min_num_features_kf"), std::string::npos);
  // Comments only: nothing changed.
  EXPECT_EQ(config::loadVoParameters(write("# nothing\n"), config::cnnSvoParameters(), warnings).max_fts,
            config::cnnSvoParameters().max_fts);
  try {
    config::loadVoParameters(write("grid_size: wide\n"), config::cnnSvoParameters(), warnings);
    ADD_FAILURE() << "a word for an integer was accepted";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("grid_size: expected an integer, found 'wide'"), std::string::npos) << e.what();
  }
  // The type the key takes, in words.
  EXPECT_NE(errorOf("grid_size: 2.5\n").find("grid_size: expected an integer, found '2.5'"), std::string::npos);
  EXPECT_NE(errorOf("reproj_thresh: far\n").find("reproj_thresh: expected a number, found 'far'"), std::string::npos);
  EXPECT_NE(errorOf("use_motion_model: maybe\n").find("use_motion_model: expected true or false, found 'maybe'"),
            std::string::npos);
  EXPECT_THROW(config::loadVoParameters(write("klt_min_level: 5\n"), config::cnnSvoParameters(), warnings),
               InputError);
  // The bounds themselves: klt_max_level 8 and max_n_kfs 3 are the last values accepted.
  EXPECT_EQ(config::loadVoParameters(write("klt_max_level: 8\n"), config::cnnSvoParameters(), warnings).klt_max_level, 8);
  EXPECT_NE(errorOf("klt_max_level: 9\n").find("klt_max_level"), std::string::npos);
  EXPECT_EQ(config::loadVoParameters(write("max_n_kfs: 3\n"), config::cnnSvoParameters(), warnings).max_n_kfs, 3);
  EXPECT_NE(errorOf("max_n_kfs: 2\n").find("max_n_kfs: expected 0 (unlimited) or more than 2"), std::string::npos);
  // Iteration counts up to 1000 (a billion hung the run at its second frame).
  for (const std::string key : {"sparse_img_align_iter", "subpix_n_iter", "poseoptim_num_iter",
                                "structureoptim_num_iter", "loba_num_iter"}) {
    EXPECT_EQ(errorOf(key + ": 1000\n"), "(accepted)") << key;
    EXPECT_NE(errorOf(key + ": 1001\n").find(key + ": expected at most 1000"), std::string::npos)
        << errorOf(key + ": 1001\n");
  }
  // Three edits from every name is no typo: no suggestion.
  EXPECT_NE(errorOf("max_ftsxyz: 1\n").find("max_ftsxyz: expected a known parameter"), std::string::npos);
  EXPECT_EQ(errorOf("max_ftsxyz: 1\n").find("did you mean"), std::string::npos) << errorOf("max_ftsxyz: 1\n");
  EXPECT_NE(errorOf("max_ftsxy: 1\n").find("(did you mean max_fts?)"), std::string::npos);
  // Which seeds take the relative test is a word (the boolean of earlier builds names them).
  EXPECT_NE(errorOf("seed_convergence_relative: true\n").find("seed_convergence_relative: expected none, cnn or all (found true)"),
            std::string::npos)
      << errorOf("seed_convergence_relative: true\n");
  EXPECT_NE(errorOf("seed_convergence_relative_thresh: 0\n").find("seed_convergence_relative_thresh: expected positive"),
            std::string::npos);
  for (const char* text : {"reproj_thresh: .nan\n", "reproj_thresh: -2.0\n", "triang_min_corner_score: .nan\n",
                           "kfselect_mindist: .nan\n", "poseoptim_thresh: .inf\n",
                           "seed_convergence_relative_thresh: .nan\n"})
    EXPECT_THROW(config::loadVoParameters(write(text), config::cnnSvoParameters(), warnings), InputError)
        << text;
  EXPECT_THROW(config::loadVoParameters((dir.path() / "missing.yaml").string(),
                                        config::cnnSvoParameters(), warnings),
               InputError);
  EXPECT_THROW(config::namedParameters("orb"), InputError);
}

// ---------------------------------------------------------------- tracking-only drives

// A 100-frame city drive at 2 m/s (curves, 6-DoF, sensor noise) with exact depth. The keyframe
// share depends on the speed relative to the scene depth: CNN-SVO's kfselect_mindist 0.01 makes
// a keyframe once the camera moved 1.3 % of the median depth since every overlapping keyframe,
// which at 10 m/s and 10 Hz is every frame (docs/BENCHMARKS.md); at 2 m/s less than 60 %.
class TrackingOnlyDrive : public ::testing::Test {
 protected:
  static void SetUpTestSuite() { drive_ = new RenderedDrive(renderDrive(100, 2.0)); }
  static void TearDownTestSuite() { delete drive_; }
  static tracking::TrackingRun run(const config::VoParameters& p) {
    return tracking::runTrackingOnly(std::make_shared<geometry::PinholeCamera>(drive_->options.camera),
                                     p, access(*drive_));
  }
  static void expectTrackedWithSmallError(const tracking::TrackingRun& r) {
    for (const auto& f : r.frames) {
      SCOPED_TRACE("frame " + std::to_string(f.report.frame_id));
      EXPECT_NE(f.report.result, tracking::FrameResult::Failure) << f.report.failure;
      // Bound: 5 cm and 0.2 degrees at every frame over the 20 m drive (measured: at most
      // 28 mm, docs/BENCHMARKS.md).
      EXPECT_LT(f.translation_error_m, 0.05);
      EXPECT_LT(f.rotation_error_deg, 0.2);
    }
  }
  static RenderedDrive* drive_;
};
RenderedDrive* TrackingOnlyDrive::drive_ = nullptr;

TEST_F(TrackingOnlyDrive, CnnSvoParametersTrackEveryFrameWithAtMost60PercentKeyframes) {
  const auto r = run(config::cnnSvoParameters());
  expectTrackedWithSmallError(r);
  EXPECT_LE(r.keyframes, 60);
  EXPECT_GE(r.keyframes, 10) << "the drive moves 20 m: keyframes must follow";
}

TEST_F(TrackingOnlyDrive, SvoParametersTrackEveryFrameWithAtMost15PercentKeyframes) {
  const auto r = run(config::svoParameters());
  expectTrackedWithSmallError(r);
  EXPECT_LE(r.keyframes, 15);
  EXPECT_GE(r.keyframes, 2);
}

TEST_F(TrackingOnlyDrive, RunsAreRepeatable) {
  const auto a = run(config::cnnSvoParameters()), b = run(config::cnnSvoParameters());
  ASSERT_EQ(a.frames.size(), b.frames.size());
  for (size_t i = 0; i < a.frames.size(); ++i)
    EXPECT_EQ(a.frames[i].report.T_world_cam.matrix(), b.frames[i].report.T_world_cam.matrix());
}

TEST(TrackingOnlyDriveFast, TheMotionModelCarriesTrackingAt30MetresPerSecond) {
  // 3 m between frames: sparse alignment started at the last pose (SVO, no motion model) is too
  // far from the new one; CNN-SVO's constant-velocity prior starts it a few centimetres off.
  const RenderedDrive d = renderDrive(30, 30.0);
  const auto cam = std::make_shared<geometry::PinholeCamera>(d.options.camera);
  const auto r = tracking::runTrackingOnly(cam, config::cnnSvoParameters(), access(d));
  int failures = 0;
  double worst = 0;
  for (const auto& f : r.frames) {
    failures += f.report.result == tracking::FrameResult::Failure;
    worst = std::max(worst, f.translation_error_m);
  }
  std::printf("measured: %d of %zu frames lost, worst error %.3f m\n", failures, r.frames.size(), worst);
  EXPECT_EQ(failures, 0);
  EXPECT_LT(worst, 0.15);
}

TEST(TrackingOnlyFaults, BlankFramesGetConstantVelocityPosesAndTrackingRecovers) {
  // 10 m/s; frames 30-34 blank, 35-36 over-exposed (gain 4, clipped).
  const RenderedDrive drive = renderDrive(60, 10.0, "blank:30-34,overexpose:35-36");
  const auto r = tracking::runTrackingOnly(std::make_shared<geometry::PinholeCamera>(drive.options.camera),
                                           config::cnnSvoParameters(), access(drive));
  ASSERT_EQ(r.frames.size(), 60u);
  for (int i = 0; i < 30; ++i)
    EXPECT_NE(r.frames[size_t(i)].report.result, tracking::FrameResult::Failure) << "frame " << i;
  // While blank: failures whose poses repeat the last motion exactly.
  for (int i = 31; i <= 34; ++i) {
    const auto& f = r.frames[size_t(i)].report;
    EXPECT_EQ(f.result, tracking::FrameResult::Failure) << "frame " << i;
    const SE3 step = r.frames[size_t(i - 1)].report.T_world_cam.inverse() * f.T_world_cam;
    const SE3 previous_step =
        r.frames[size_t(i - 2)].report.T_world_cam.inverse() * r.frames[size_t(i - 1)].report.T_world_cam;
    EXPECT_LT((step.inverse() * previous_step).log().norm(), 1e-9) << "constant velocity at frame " << i;
  }
  // Recovery: tracked again within five frames of the last faulty one, and from then on.
  int recovered_at = -1;
  for (int i = 35; i < 60 && recovered_at < 0; ++i)
    if (r.frames[size_t(i)].report.relocalized()) recovered_at = i;
  ASSERT_GE(recovered_at, 35);
  EXPECT_LE(recovered_at, 41);
  // Five blind frames at 1 m each leave the closest keyframe too far behind for its
  // alignment: CNN-SVO's path recovers, new points on the last frame from its depth prior
  // (measured: at frame 36, from frame 35's).
  EXPECT_EQ(r.frames[size_t(recovered_at)].report.recovery, tracking::FrameReport::Recovery::DepthPrior);
  for (int i = 45; i < 60; ++i)
    EXPECT_NE(r.frames[size_t(i)].report.result, tracking::FrameResult::Failure) << "frame " << i;
  // Five blind frames at 1 m each: the extrapolation error stays within 15 cm.
  EXPECT_LT(r.frames.back().translation_error_m, 0.15);
}

TEST(TrackingOnlyFaults, ADepthPriorRecoveryKeepsTheMapWithinItsSize) {
  // The recovery's keyframe joins the map outside makeKeyframe, which once alone applied the
  // size limit, one keyframe at a time: each recovery left the map one keyframe over
  // max_n_kfs for good (7 of 5 here after two).
  const RenderedDrive drive = renderDrive(60, 10.0, "blank:30-34,overexpose:35-36");
  tracking::FrameHandlerOptions options;
  options.parameters = config::cnnSvoParameters();
  options.parameters.max_n_kfs = 5;
  options.tracking_only = true;
  tracking::RecentDepth depth;
  tracking::FrameHandler handler(std::make_shared<geometry::PinholeCamera>(drive.options.camera), options,
                                 [&](const map::Frame& f) { return depth.get(f.id()); });
  size_t largest = 0;
  const auto r = tracking::runSequence(handler, access(drive), depth, [&](const tracking::TrackedFrame&) {
    largest = std::max(largest, handler.map().size());
  });
  const bool recovered = std::any_of(r.frames.begin(), r.frames.end(), [](const tracking::TrackedFrame& f) {
    return f.report.recovery == tracking::FrameReport::Recovery::DepthPrior;
  });
  ASSERT_TRUE(recovered) << "the drive's blank frames end in a depth-prior recovery";
  EXPECT_EQ(largest, 5u);
}

TEST(TrackingOnlyFaults, WithoutTheMotionModelALostFrameStaysAtTheLastPose) {
  // use_motion_model: false (SVO's setting): CNN-SVO computes no velocity then, so a blank
  // frame is placed at the last pose, not extrapolated (they were moved on by the last
  // motion). 2 m/s, frames 25-27 blank.
  const RenderedDrive drive = renderDrive(28, 2.0, "blank:25-27");
  config::VoParameters p = config::cnnSvoParameters();
  p.use_motion_model = false;
  const auto r = tracking::runTrackingOnly(std::make_shared<geometry::PinholeCamera>(drive.options.camera), p,
                                           access(drive));
  ASSERT_EQ(r.frames.size(), 28u);
  ASSERT_NE(r.frames[24].report.result, tracking::FrameResult::Failure);
  const SE3 last = r.frames[24].report.T_world_cam;
  ASSERT_GT((last.translation() - r.frames[23].report.T_world_cam.translation()).norm(), 0.1) << "moving";
  for (int i = 25; i <= 27; ++i) {
    EXPECT_EQ(r.frames[size_t(i)].report.result, tracking::FrameResult::Failure) << "frame " << i;
    EXPECT_LT((r.frames[size_t(i)].report.T_world_cam.inverse() * last).log().norm(), 1e-12) << "frame " << i;
  }
}

TEST(TrackingOnlyFaults, TheDepthPriorRecoveryNeedsMoreThanInitMinTrackedPoints) {
  // The loss above, with the depth map of frame 35 (whose points recover frame 36) valid only
  // on its left fifth: its corners there get points, too few for init_min_tracked (120), so
  // frame 36 stays lost and a later frame recovers.
  const RenderedDrive drive = renderDrive(40, 10.0, "blank:30-34,overexpose:35-36");
  const auto cam = std::make_shared<geometry::PinholeCamera>(drive.options.camera);
  tracking::RecentDepth depth;
  tracking::FrameHandlerOptions options;
  options.tracking_only = true;
  tracking::FrameHandler handler(cam, options, [&](const map::Frame& f) {
    cv::Mat d = depth.get(f.id());
    if (f.id() != 35) return d;
    cv::Mat masked = d.clone();
    masked.colRange(d.cols / 5, d.cols).setTo(std::numeric_limits<float>::quiet_NaN());
    return masked;
  });
  const auto r = tracking::runSequence(handler, access(drive), depth);
  const auto& lost = r.frames[36].report;
  std::cout << "frame 36: " << lost.new_points << " points from frame 35's masked depth\n";
  EXPECT_EQ(lost.result, tracking::FrameResult::Failure);
  EXPECT_GT(lost.new_points, 0) << "some corners had depth";
  EXPECT_LE(lost.new_points, options.parameters.init_min_tracked);
  int recovered_at = -1;
  for (int i = 35; i < 40 && recovered_at < 0; ++i)
    if (r.frames[size_t(i)].report.relocalized()) recovered_at = i;
  EXPECT_GT(recovered_at, 36);
  for (int i = recovered_at; i < 40; ++i)
    EXPECT_NE(r.frames[size_t(i)].report.result, tracking::FrameResult::Failure) << "frame " << i;
}

TEST(TrackingOnlyFaults, AfterAShortLossTheClosestKeyframeRelocalises) {
  // 2 m/s, frames 25-27 blank (0.6 m): SVO's path, the closest keyframe aligned to the first
  // good frame, recovers it (CNN-SVO's depth-prior path needs the last frame's features, and the
  // last frame is blank).
  const RenderedDrive drive = renderDrive(40, 2.0, "blank:25-27");
  const auto r = tracking::runTrackingOnly(std::make_shared<geometry::PinholeCamera>(drive.options.camera),
                                           config::cnnSvoParameters(), access(drive));
  ASSERT_EQ(r.frames.size(), 40u);
  for (int i = 25; i <= 27; ++i) EXPECT_EQ(r.frames[size_t(i)].report.result, tracking::FrameResult::Failure);
  const auto& first_good = r.frames[28].report;
  EXPECT_TRUE(first_good.relocalized());
  EXPECT_EQ(first_good.recovery, tracking::FrameReport::Recovery::ClosestKeyframe);
  for (int i = 28; i < 40; ++i) {
    EXPECT_NE(r.frames[size_t(i)].report.result, tracking::FrameResult::Failure) << "frame " << i;
    EXPECT_LT(r.frames[size_t(i)].translation_error_m, 0.03) << "frame " << i;  // measured 5.1-8.7 mm
  }
}

TEST(TrackingOnlyFaults, ARecoveryFromTheClosestKeyframeKeepsTheVelocityFromBeforeTheLoss) {
  // The car brakes from 2 to 1 m/s while frames 25-27 are blank, so their extrapolated poses run
  // ahead of it; frame 28 is found again by the closest keyframe, at its true pose, and frame 29
  // is blank again. The pose before frame 28 was extrapolated, not measured: the motion from it
  // to frame 28 (backwards, measured 0.2 m) is no velocity, and frame 29 must repeat the last
  // measured motion (SVO's path; CNN-SVO measures the velocity in tracked frames only).
  synth::PathOptions path;
  path.frames = 70;
  path.speed_mps = 1.0;
  const auto fine = synth::makeParametricPath(path);  // 0.1 m per frame
  RenderedDrive d;
  for (int i = 0; i < 35; ++i) d.options.poses.push_back(fine[size_t(i <= 24 ? 2 * i : 24 + i)]);
  d.options.formation.faults = synth::parseFaultSpec("blank:25-27,blank:29-29");
  const synth::SyntheticDrive drive(d.options);
  for (int i = 0; i < 35; ++i) d.frames.push_back(drive.render(i));
  const auto r = tracking::runTrackingOnly(std::make_shared<geometry::PinholeCamera>(d.options.camera),
                                           config::cnnSvoParameters(), access(d));
  ASSERT_EQ(r.frames.size(), 35u);
  const auto pose = [&](int i) { return r.frames[size_t(i)].report.T_world_cam; };
  ASSERT_NE(r.frames[24].report.result, tracking::FrameResult::Failure);
  ASSERT_NE(r.frames[23].report.result, tracking::FrameResult::Failure);
  ASSERT_EQ(r.frames[28].report.recovery, tracking::FrameReport::Recovery::ClosestKeyframe);
  EXPECT_LT(r.frames[28].translation_error_m, 0.03);
  const SE3 across_the_loss = pose(27).inverse() * pose(28);
  std::printf("measured: from extrapolated frame 27 to frame 28 %.3f m\n", across_the_loss.translation().norm());
  ASSERT_EQ(r.frames[29].report.result, tracking::FrameResult::Failure);
  const SE3 before_the_loss = pose(23).inverse() * pose(24);
  EXPECT_LT((before_the_loss.inverse() * (pose(28).inverse() * pose(29))).log().norm(), 1e-9);
  for (int i = 30; i < 35; ++i)
    EXPECT_NE(r.frames[size_t(i)].report.result, tracking::FrameResult::Failure) << "frame " << i;
}

TEST(TrackingOnlyFaults, TheClosestKeyframeRelocalisesOnlyWithMoreThanTheMinimumAligned) {
  // SVO accepts the closest keyframe's alignment when it keeps more than 30 features. The short
  // loss above, to its first good frame, run with the minimum just below and at the count its
  // alignment kept: below, the same recovery; at it, refused (the blank last frame leaves the
  // depth-prior path nothing either), so the frame stays lost.
  const RenderedDrive drive = renderDrive(29, 2.0, "blank:25-27");
  const auto cam = std::make_shared<geometry::PinholeCamera>(drive.options.camera);
  const auto firstGoodFrame = [&](int min_tracked) {
    tracking::RecentDepth depth;
    tracking::FrameHandlerOptions options;
    options.tracking_only = true;
    options.relocalization_min_tracked = min_tracked;
    tracking::FrameHandler handler(cam, options, [&](const map::Frame& f) { return depth.get(f.id()); });
    return tracking::runSequence(handler, access(drive), depth).frames.back().report;
  };
  const auto by_default = firstGoodFrame(30);
  ASSERT_EQ(by_default.recovery, tracking::FrameReport::Recovery::ClosestKeyframe);
  const int aligned = by_default.sparse_alignment_features;
  std::cout << "the closest keyframe's alignment kept " << aligned << " features\n";
  ASSERT_GT(aligned, 30);
  const auto below = firstGoodFrame(aligned - 1);
  EXPECT_EQ(below.recovery, tracking::FrameReport::Recovery::ClosestKeyframe);
  EXPECT_EQ(below.T_world_cam.matrix(), by_default.T_world_cam.matrix());
  const auto at = firstGoodFrame(aligned);
  EXPECT_EQ(at.recovery, tracking::FrameReport::Recovery::None);
  EXPECT_EQ(at.result, tracking::FrameResult::Failure);
  EXPECT_EQ(at.sparse_alignment_features, aligned) << "the same alignment, refused";
}

TEST(FrameHandlerInitialisation, AFailedSecondFrameRestartsTheMapFromItself) {
  // The 150-frame curves drive opens on a parked box close on the right, depth from the
  // simulated network (8 % scale error, smooth and per-pixel errors, blurred edges), and frame 1
  // over-exposed (gain 4, clipped): its reprojection matches a handful of the 50 points needed.
  // The second-frame stage once kept the first keyframe and stayed lost for 52 frames; SVO
  // resets after a failure while initialising, and with a depth prior the failed frame starts
  // the map again at once.
  synth::DriveOptions options;
  synth::PathOptions path;
  path.frames = 150;
  options.poses = synth::makeParametricPath(path);
  options.formation.faults = synth::parseFaultSpec("overexpose:1-1:gain=4");
  const synth::SyntheticDrive drive(options);
  const depth::SimulatedDepthPredictor simulated;
  std::vector<synth::DriveFrame> frames;
  for (int i = 0; i < 12; ++i) frames.push_back(drive.render(i));
  tracking::SequenceAccess access;
  access.count = int(frames.size());
  access.read = [&](int i, cv::Mat& image, cv::Mat& depth, SE3& T) {
    image = frames[size_t(i)].image;
    depth = simulated.degrade(frames[size_t(i)].depth, i);
    T = options.poses[size_t(i)];
  };
  const auto r = tracking::runTrackingOnly(std::make_shared<geometry::PinholeCamera>(options.camera),
                                           config::cnnSvoParameters(), access);
  ASSERT_EQ(r.frames.size(), 12u);
  const auto& second = r.frames[1].report;
  EXPECT_EQ(second.result, tracking::FrameResult::Failure) << "the case this test is about";
  EXPECT_NE(second.failure.find("initialisation restarted"), std::string::npos) << second.failure;
  // Frame 1 is then the map's one keyframe and keeps the features and points the restart gave
  // it (they were once cleared as a lost frame's, leaving the map's first keyframe empty).
  tracking::FrameHandlerOptions handler_options;
  handler_options.parameters = config::cnnSvoParameters();
  handler_options.tracking_only = true;
  tracking::FrameHandler handler(std::make_shared<geometry::PinholeCamera>(options.camera), handler_options,
                                 [&](const map::Frame& f) { return simulated.degrade(frames[size_t(f.id())].depth, f.id()); });
  handler.addImage(frames[0].image, 0.0);
  const auto restarted = handler.addImage(frames[1].image, 1.0);
  ASSERT_NE(restarted.failure.find("initialisation restarted"), std::string::npos) << restarted.failure;
  EXPECT_TRUE(restarted.initialisation_restarted);
  EXPECT_TRUE(second.initialisation_restarted);
  EXPECT_FALSE(r.frames[0].report.initialisation_restarted);
  ASSERT_EQ(handler.map().size(), 1u);
  const map::Frame& first = *handler.map().keyframes().front();
  EXPECT_EQ(first.id(), 1);
  int with_points = 0;
  for (const map::Feature& f : first.features()) with_points += f.observesMapPoint();
  EXPECT_EQ(with_points, restarted.new_points);
  EXPECT_GE(with_points, 100);
  // Every failure restarts at once, so none follows another; measured in this tracking-only run
  // (no depth filter): frames 1 and 5 lost, the others tracked.
  int tracked = 0;
  for (size_t i = 2; i < r.frames.size(); ++i) {
    const bool lost = r.frames[i].report.result == tracking::FrameResult::Failure;
    tracked += !lost;
    if (lost) {
      EXPECT_TRUE(r.frames[i].report.initialisation_restarted) << "frame " << i << ": each loss restarts";
    }
    if (lost) {
      EXPECT_NE(r.frames[i - 1].report.result, tracking::FrameResult::Failure) << "frames " << i - 1 << "-" << i;
      EXPECT_NE(r.frames[i].report.failure.find("initialisation restarted"), std::string::npos)
          << r.frames[i].report.failure;
    }
  }
  EXPECT_GE(tracked, 8);
}

TEST(FrameHandlerInitialisation, ARestartedMapsFirstTrackedFrameIsNotComparedWithTheOldMap) {
  // 2 m/s; after frame 1 the drive jumps 30 m on (a cut), so frame 2 matches nothing of the
  // first keyframe and restarts the map from itself. The drop test compares a frame's matches
  // with the last tracked frame's; with no drop allowed (quality_max_drop_fts 0), frame 3 would
  // be "thin" against frame 1's count from the old map and be forced to a keyframe. The count
  // goes with the old map (SVO): frame 3 is a plain frame of the new one, frame 4 (fewer
  // matches than frame 3) the thin keyframe.
  synth::PathOptions path;
  path.frames = 200;
  path.speed_mps = 2.0;
  const auto fine = synth::makeParametricPath(path);
  RenderedDrive d;
  for (int i = 0; i < 5; ++i) d.options.poses.push_back(fine[size_t(i < 2 ? i : 150 + i)]);
  const synth::SyntheticDrive drive(d.options);
  for (int i = 0; i < 5; ++i) d.frames.push_back(drive.render(i));
  config::VoParameters p = config::cnnSvoParameters();
  p.quality_max_drop_fts = 0;
  const auto r = tracking::runTrackingOnly(std::make_shared<geometry::PinholeCamera>(d.options.camera), p, access(d));
  ASSERT_EQ(r.frames.size(), 5u);
  const auto report = [&](int i) { return r.frames[size_t(i)].report; };
  ASSERT_EQ(report(1).result, tracking::FrameResult::NoKeyframe);
  ASSERT_TRUE(report(2).initialisation_restarted);
  ASSERT_EQ(report(3).stage, tracking::Stage::SecondFrame);
  std::printf("measured: matches frame 1 %d (old map), frame 3 %d, frame 4 %d\n", report(1).reprojected_matches,
              report(3).reprojected_matches, report(4).reprojected_matches);
  ASSERT_LT(report(3).reprojected_matches, report(1).reprojected_matches) << "the case this test is about";
  EXPECT_EQ(report(3).result, tracking::FrameResult::NoKeyframe);
  ASSERT_LT(report(4).reprojected_matches, report(3).reprojected_matches);
  EXPECT_EQ(report(4).result, tracking::FrameResult::Keyframe) << "the drop test still works in the new map";
  // And it is the drop test that makes frame 4 a keyframe, not its motion: with CNN-SVO's drop
  // allowance it is a plain frame.
  const auto lax = tracking::runTrackingOnly(std::make_shared<geometry::PinholeCamera>(d.options.camera),
                                             config::cnnSvoParameters(), access(d));
  EXPECT_EQ(lax.frames[4].report.result, tracking::FrameResult::NoKeyframe);
}

TEST(FrameHandlerInitialisation, ARestartedFirstMapStartsWithoutAVelocity) {
  // Frame 1 over-exposed at 20 and 30 m/s: its tracking fails and the map restarts from it, at
  // its unverified alignment. The motion from frame 0 to that pose is no velocity: with it, the
  // new map's next frame was aligned from a wrong prior and the map restarted again frame after
  // frame (measured: 20 m/s frames 1-6, 30 m/s frames 1-7, 3-14 m off each). As after a first
  // frame, the next one searches its first step (alignFirstStep): tracked from frame 3 on.
  for (const double speed : {20.0, 30.0}) {
    SCOPED_TRACE("speed " + std::to_string(speed));
    const RenderedDrive d = renderDrive(8, speed, "overexpose:1-1:gain=4");
    const auto r = tracking::runTrackingOnly(std::make_shared<geometry::PinholeCamera>(d.options.camera),
                                             config::cnnSvoParameters(), access(d));
    ASSERT_EQ(r.frames.size(), 8u);
    ASSERT_TRUE(r.frames[1].report.initialisation_restarted) << "the case this test is about";
    for (int i = 3; i < 8; ++i) {
      const auto& f = r.frames[size_t(i)].report;
      EXPECT_NE(f.result, tracking::FrameResult::Failure) << "frame " << i << ": " << f.failure;
      EXPECT_FALSE(f.initialisation_restarted) << "frame " << i;
      const SE3 step = r.frames[size_t(i - 1)].report.T_world_cam.inverse() * f.T_world_cam;
      const SE3 truth = d.options.poses[size_t(i - 1)].inverse() * d.options.poses[size_t(i)];
      EXPECT_LT((step.translation() - truth.translation()).norm(), 0.05) << "frame " << i;  // measured under 1 cm
    }
  }
}

TEST(FrameHandlerInitialisation, TheFirstStepIsFoundWithoutAVelocity) {
  // 10 m/s: frame 1 is 1 m ahead of the first keyframe and there is no velocity yet. Aligned
  // from the keyframe's own pose only, these two scenes' frame 1 ended 0.93 m (seed 6) and
  // 0.78 m (seed 13, lost) from the truth; the forward-step starts find it (measured 1 and 7 mm).
  for (const std::uint32_t seed : {6u, 13u}) {
    SCOPED_TRACE("scene seed " + std::to_string(seed));
    const RenderedDrive d = test::renderBenchmarkScene(seed, 3);
    const synth::DriveOptions& options = d.options;
    const std::vector<synth::DriveFrame>& frames = d.frames;
    tracking::SequenceAccess access;
    access.count = 3;
    access.read = [&](int i, cv::Mat& image, cv::Mat& depth, SE3& T) {
      image = frames[size_t(i)].image;
      depth = frames[size_t(i)].depth;
      T = options.poses[size_t(i)];
    };
    const auto r = tracking::runTrackingOnly(std::make_shared<geometry::PinholeCamera>(options.camera),
                                             config::cnnSvoParameters(), access);
    ASSERT_EQ(r.frames.size(), 3u);
    for (int i = 1; i < 3; ++i) {
      EXPECT_NE(r.frames[size_t(i)].report.result, tracking::FrameResult::Failure) << "frame " << i;
      EXPECT_LT(r.frames[size_t(i)].translation_error_m, 0.02) << "frame " << i;
    }
  }
}

TEST(FrameHandlerInitialisation, ABlankFrameBeforeTheFirstKeyframeGivesNoVelocity) {
  // A grey frame without depth (an over-exposed start) before a 20 m/s drive: it fails and
  // keeps the identity, as the first keyframe then does. Fed to the motion model, the two made
  // an identity "velocity", so the second frame took the single start from the keyframe's
  // pose, not the forward-step starts, 2 m short: it was lost and the map restarted 2.18 m
  // wrong (a reviewer's run). Frames before the first keyframe restart the model instead.
  const RenderedDrive d = renderDrive(4, 20.0);
  tracking::SequenceAccess access;
  access.count = 4;
  access.read = [&](int i, cv::Mat& image, cv::Mat& depth, SE3& T) {
    const size_t k = size_t(std::max(i - 1, 0));
    image = i == 0 ? cv::Mat(d.frames[0].image.size(), CV_8UC1, cv::Scalar(128)) : d.frames[k].image;
    depth = i == 0 ? cv::Mat() : d.frames[k].depth;
    T = d.options.poses[k];
  };
  const auto r = tracking::runTrackingOnly(std::make_shared<geometry::PinholeCamera>(d.options.camera),
                                           config::cnnSvoParameters(), access);
  ASSERT_EQ(r.frames.size(), 4u);
  EXPECT_EQ(r.frames[0].report.result, tracking::FrameResult::Failure) << "the grey frame";
  EXPECT_EQ(r.frames[1].report.result, tracking::FrameResult::Keyframe) << "the first keyframe";
  for (int i = 2; i < 4; ++i) {
    EXPECT_NE(r.frames[size_t(i)].report.result, tracking::FrameResult::Failure) << "frame " << i;
    EXPECT_LT(r.frames[size_t(i)].translation_error_m, 0.02) << "frame " << i;
  }
}

// ---------------------------------------------------------------- SVO's KLT + homography init

namespace {
std::shared_ptr<map::Frame> driveFrame(const RenderedDrive& d, int i,
                                       const std::shared_ptr<geometry::PinholeCamera>& cam) {
  return std::make_shared<map::Frame>(i, 0.1 * i, cam, d.frames[size_t(i)].image, 5);
}
}  // namespace

TEST(KltHomographyInit, TwoViewsGiveTheTrueMotionDirectionAndAMapAtMapScale) {
  const RenderedDrive d = renderDrive(12, 10.0, "blank:11-11");
  const auto cam = std::make_shared<geometry::PinholeCamera>(d.options.camera);
  // The CNN-SVO parameter set's thresholds (20 px median displacement, 120 tracks). With SVO's
  // 50 px the tracks of this drive are too inaccurate by then: measured 110 tracks at 67 px,
  // median KLT error 2.25 px against the true flow, 38 within 2 px of the best motion, below
  // init_min_inliers 40 (the initialisation then restarts, as SVO resets).
  const config::VoParameters params = config::cnnSvoParameters();
  tracking::KltHomographyInit init(params);
  auto first = driveFrame(d, 0, cam);
  ASSERT_TRUE(init.addFirstFrame(first));
  EXPECT_GE(init.featureCount(), 100);
  // The same frame again: no displacement, no keyframe yet.
  const auto none = init.addSecondFrame(*driveFrame(d, 0, cam));
  EXPECT_EQ(none.kind, tracking::KltInitResult::Kind::NoKeyframe) << none.why;
  EXPECT_LT(none.median_disparity, 0.5);
  tracking::KltInitResult r;
  int second = 1;
  for (; second <= 10; ++second) {
    r = init.addSecondFrame(*driveFrame(d, second, cam));
    if (r.kind != tracking::KltInitResult::Kind::NoKeyframe) break;
  }
  ASSERT_EQ(r.kind, tracking::KltInitResult::Kind::Success) << r.why;
  EXPECT_GE(r.inliers, params.init_min_inliers);
  EXPECT_GE(r.median_disparity, params.init_min_disparity);
  // Against the truth: T_cur_ref = T_cur_world * T_world_ref.
  const SE3 truth = d.options.poses[size_t(second)].inverse() * d.options.poses[0];
  const double rotation_error_deg =
      (truth.rotation().inverse() * r.T_cur_ref.rotation()).log().norm() * 180.0 / M_PI;
  const double direction_error_deg =
      std::acos(std::clamp(truth.translation().normalized().dot(r.T_cur_ref.translation().normalized()), -1.0, 1.0)) *
      180.0 / M_PI;
  std::printf("measured: second view at frame %d, %d inliers, rotation error %.3f deg, direction error %.3f deg\n",
              second, r.inliers, rotation_error_deg, direction_error_deg);
  EXPECT_LT(rotation_error_deg, 0.5);
  EXPECT_LT(direction_error_deg, 3.0);
  // The map's scale: the median depth in the second camera is map_scale (1).
  std::vector<double> z;
  for (const Vec3& X : r.points_ref) z.push_back((r.T_cur_ref * X).z());
  std::nth_element(z.begin(), z.begin() + long(z.size() / 2), z.end());
  EXPECT_NEAR(z[z.size() / 2], 1.0, 0.05);
  // Each point reprojects onto its tracks in both views within the 2 px threshold.
  for (size_t i = 0; i < r.points_ref.size(); ++i) {
    EXPECT_LT((cam->project(r.points_ref[i]) - r.px_ref[i]).norm(), 2.0 + 1e-9);
    EXPECT_LT((cam->project(r.T_cur_ref * r.points_ref[i]) - r.px_cur[i]).norm(), 2.0 + 1e-9);
    // SVO keeps the points 10 px inside both images (forward motion carries tracks to the edge).
    EXPECT_TRUE(cam->isInFrame(r.px_ref[i], 10) && cam->isInFrame(r.px_cur[i], 10)) << i;
  }
  // A blank frame loses the tracks: failure.
  tracking::KltHomographyInit again(params);
  ASSERT_TRUE(again.addFirstFrame(driveFrame(d, 10, cam)));
  EXPECT_EQ(again.addSecondFrame(*driveFrame(d, 11, cam)).kind, tracking::KltInitResult::Kind::Failure);
}

TEST(KltHomographyInit, TracksFollowAJumpOfSeveralFramesThroughTheCoarseLevels) {
  // Frame 0 to frame 4 at once (4 m on): flows of tens of pixels at the image's sides, which
  // KLT follows only from its coarse pyramid levels (SVO: maxLevel 4).
  const RenderedDrive d = renderDrive(5, 10.0);
  const auto cam = std::make_shared<geometry::PinholeCamera>(d.options.camera);
  tracking::KltHomographyInit init(config::cnnSvoParameters());
  ASSERT_TRUE(init.addFirstFrame(driveFrame(d, 0, cam)));
  const int features = init.featureCount();
  const auto r = init.addSecondFrame(*driveFrame(d, 4, cam));
  std::printf("measured: %d of %d tracked, median disparity %.1f px, %s\n", r.tracked, features,
              r.median_disparity, r.why.c_str());
  // Measured 175 of 200 tracked, median 31.4 px; from level 1 alone tracks stop short of the
  // true flow (median 17.7 px) and no second view is found.
  EXPECT_EQ(r.kind, tracking::KltInitResult::Kind::Success) << r.why;
  EXPECT_GT(r.median_disparity, 25.0);
}

TEST(FrameHandlerInitialisation, TheFirstMapHasTheDepthPriorsScale) {
  // CNN-SVO's first map: keyframe 1's points straight from the (simulated) network's depth,
  // keyframe 2 by sparse alignment to them. The map's scale is then the prior's: the simulated
  // network's 8 % scale error, within its smooth (7 %) and per-pixel (3 %) errors.
  // The first frames of the 40-frame drive (a street laid out for 40 m: a drive of 8 frames
  // would look down a street that ends after 8 m).
  RenderedDrive d;
  synth::PathOptions path;
  path.frames = 40;
  d.options.poses = synth::makeParametricPath(path);
  const synth::SyntheticDrive drive(d.options);
  for (int k = 0; k < 8; ++k) d.frames.push_back(drive.render(k));
  const auto cam = std::make_shared<geometry::PinholeCamera>(d.options.camera);
  const depth::SimulatedDepthPredictor simulated;  // scale 1.08
  tracking::FrameHandlerOptions options;
  options.parameters = config::cnnSvoParameters();
  tracking::FrameHandler handler(cam, options, [&](const map::Frame& f) {
    return simulated.degrade(d.frames[size_t(f.id())].depth, f.id());
  });
  int i = 0;
  for (; i < 8 && handler.map().size() < 2; ++i) handler.addImage(d.frames[size_t(i)].image, 0.1 * i);
  ASSERT_EQ(handler.map().size(), 2u) << "the first map did not form in 8 frames";
  const auto& kfs = handler.map().keyframes();
  const map::Frame& first = *kfs[0];
  const map::Frame& second = *kfs[1];
  // Point depths in keyframe 1 against the rendered depth at their pixels.
  std::vector<double> ratio;
  for (const map::Feature& f : first.features()) {
    if (!f.point) continue;
    const float z_true = d.frames[size_t(first.id())].depth.at<float>(int(f.px.y()), int(f.px.x()));
    if (!std::isfinite(z_true)) continue;
    ratio.push_back((first.T_cam_world() * f.point->position_world).z() / double(z_true));
  }
  ASSERT_GT(ratio.size(), 100u);
  std::nth_element(ratio.begin(), ratio.begin() + long(ratio.size() / 2), ratio.end());
  const double point_scale = ratio[ratio.size() / 2];
  // The motion between the two keyframes against the true one.
  const SE3 true_motion = d.options.poses[size_t(second.id())].inverse() * d.options.poses[size_t(first.id())];
  const SE3 motion = second.T_cam_world() * first.T_world_cam();
  const double motion_scale = motion.translation().norm() / true_motion.translation().norm();
  std::printf("measured: keyframes %d and %d, point depth scale %.4f, motion scale %.4f\n", first.id(),
              second.id(), point_scale, motion_scale);
  EXPECT_NEAR(point_scale, 1.08, 0.03);
  EXPECT_NEAR(motion_scale, 1.08, 0.05);
}

TEST(FrameHandlerInitialisation, AFirstKeyframeNeedsAsManyPointsAsTheSecondFrameMustKeep) {
  // CNN-SVO accepts a first keyframe of 100 points and then needs 120 of them in view: a first
  // keyframe of 100-119 points restarted the map on every following frame. The first frame of
  // the drive has n points with depth: init_min_tracked n accepts it, n + 1 refuses it.
  const RenderedDrive& d = test::renderDrive(2);
  const auto cam = std::make_shared<geometry::PinholeCamera>(d.options.camera);
  const auto depthOf = [&](const map::Frame& f) { return d.frames[size_t(f.id())].depth; };
  tracking::FrameHandlerOptions options;
  options.parameters = config::cnnSvoParameters();
  int n = 0;
  {
    tracking::FrameHandler handler(cam, options, depthOf);
    const auto first = handler.addImage(d.frames[0].image, 0.0);
    ASSERT_EQ(first.result, tracking::FrameResult::Keyframe);
    n = first.new_points;
  }
  ASSERT_GT(n, 120);
  for (const int needed : {n, n + 1}) {
    options.parameters.init_min_tracked = needed;
    tracking::FrameHandler handler(cam, options, depthOf);
    const auto first = handler.addImage(d.frames[0].image, 0.0);
    EXPECT_EQ(first.result == tracking::FrameResult::Keyframe, needed <= n) << "init_min_tracked " << needed;
    EXPECT_EQ(handler.map().size(), needed <= n ? 1u : 0u);
    if (needed > n) {
      EXPECT_NE(first.failure.find("need " + std::to_string(n + 1)), std::string::npos) << first.failure;
    }
  }
}

TEST(FrameHandlerInitialisation, TheSecondKeyframeNeedsTheMedianDisplacementOfInitMinDisparity) {
  // CNN-SVO accepts the second frame as keyframe 2 when the first keyframe's points in view
  // (10 px margin) moved by init_min_disparity (20 px) at the median. The displacement is
  // computed here independently, at the true pose (the first map has the true depth, so its
  // scale is 1); thresholds 5 % either side of it must fall either side of the decision. The
  // mean differs from the median by more than that here (asserted), so a mean would fail too.
  const RenderedDrive& d = test::renderDrive(2);
  const auto cam = std::make_shared<geometry::PinholeCamera>(d.options.camera);
  const auto depthOf = [&](const map::Frame& f) { return d.frames[size_t(f.id())].depth; };
  tracking::FrameHandlerOptions options;
  options.parameters = config::cnnSvoParameters();
  std::vector<double> moved;
  {
    tracking::FrameHandler handler(cam, options, depthOf);
    ASSERT_EQ(handler.addImage(d.frames[0].image, 0.0).result, tracking::FrameResult::Keyframe);
    const SE3 T_cam1_world = d.options.poses[1].inverse();
    for (const map::Feature& f : handler.map().keyframes().front()->features()) {
      if (!f.observesMapPoint()) continue;
      const geometry::Vec3 c = T_cam1_world * f.point->position_world;
      if (c.z() <= 0) continue;
      const geometry::Vec2 px = cam->project(c);
      if (cam->isInFrame(px, 10)) moved.push_back((px - f.px).norm());
    }
  }
  ASSERT_GT(int(moved.size()), options.parameters.init_min_tracked);
  std::sort(moved.begin(), moved.end());
  const double median = moved[moved.size() / 2];
  double mean = 0;
  for (const double m : moved) mean += m / double(moved.size());
  std::printf("measured: %zu points in view, median displacement %.2f px, mean %.2f px\n", moved.size(), median,
              mean);
  ASSERT_TRUE(mean > 1.05 * median || mean < 0.95 * median) << "the case this test tells apart";
  for (const double factor : {0.95, 1.05}) {
    options.parameters.init_min_disparity = factor * median;
    tracking::FrameHandler handler(cam, options, depthOf);
    ASSERT_EQ(handler.addImage(d.frames[0].image, 0.0).result, tracking::FrameResult::Keyframe);
    const auto second = handler.addImage(d.frames[1].image, 0.1);
    ASSERT_NE(second.result, tracking::FrameResult::Failure) << second.failure;
    EXPECT_EQ(second.result == tracking::FrameResult::Keyframe, factor < 1) << "init_min_disparity " << factor << " x median";
    EXPECT_EQ(handler.map().size(), factor < 1 ? 2u : 1u);
  }
}

TEST(FrameHandlerInitialisation, TheSecondFrameCountsOnlyLivePointsOfTheFirstKeyframe) {
  // Points of the first keyframe deleted meanwhile (by the reprojector's failures, or BA) once
  // counted towards the 120 in view the first map needs, so the frame was tracked against the
  // 50 left, lost, and only then restarted the map. All but 50 deleted: the second frame
  // restarts the map from itself at once, as a new first keyframe and not a lost frame.
  const RenderedDrive& d = test::renderDrive(2);
  const auto cam = std::make_shared<geometry::PinholeCamera>(d.options.camera);
  tracking::FrameHandlerOptions options;
  options.parameters = config::cnnSvoParameters();
  tracking::FrameHandler handler(cam, options, [&](const map::Frame& f) { return d.frames[size_t(f.id())].depth; });
  ASSERT_EQ(handler.addImage(d.frames[0].image, 0.0).result, tracking::FrameResult::Keyframe);
  int live = 0;
  for (const map::Feature& f : handler.map().keyframes().front()->features())
    if (f.point && ++live > 50) f.point->type = map::PointType::Deleted;
  ASSERT_GT(live, 150);
  const auto second = handler.addImage(d.frames[1].image, 0.1);
  EXPECT_EQ(second.result, tracking::FrameResult::Keyframe) << second.failure;
  ASSERT_EQ(handler.map().size(), 1u);
  EXPECT_EQ(handler.map().keyframes().front()->id(), 1) << "the first map restarted from frame 1";
}

TEST(FrameHandlerInitialisation, BlankFramesDoNotWaitForTheNetwork) {
  // While the frames are blank, the tracker is lost and asks for a depth prior to start again;
  // it once asked the network for every blank frame (each a blocking inference) and then found
  // no corner to put a point on. Now it asks only for frames with enough corners.
  const RenderedDrive d = test::renderDrive(12, 10.0, "blank:4-7");
  const auto cam = std::make_shared<geometry::PinholeCamera>(d.options.camera);
  tracking::FrameHandlerOptions options;
  options.parameters = config::cnnSvoParameters();
  int requests = 0, blank_requests = 0;
  tracking::FrameHandler handler(cam, options, [&](const map::Frame& f) {
    ++requests;
    cv::Scalar mean, stddev;
    cv::meanStdDev(f.image(0), mean, stddev);
    blank_requests += stddev[0] < 1.0;
    return d.frames[size_t(f.id())].depth;
  });
  int lost = 0;
  for (int i = 0; i < 12; ++i) lost += handler.addImage(d.frames[size_t(i)].image, 0.1 * i).result == tracking::FrameResult::Failure;
  std::printf("measured: %d frames lost, %d depth requests\n", lost, requests);
  EXPECT_GE(lost, 4) << "the case this test is about: lost while blank";
  EXPECT_GE(requests, 2) << "the first frame, and the recovery after the blank frames";
  EXPECT_EQ(blank_requests, 0);
}

// Tracks frames 0..5 of a 10 m/s drive with exact depth (tracking only), then moves `n` of
// the map points the last frame matched by 4 px sideways (random directions, as seen from the
// last frame) and tracks frame 6. The matcher still finds their texture where it is, so each
// moved point is an observation about 4 px from its projection: an outlier (poseoptim_thresh
// 2 px). n < 0: all but -n of them.
struct OutlierRun {
  tracking::FrameReport report;
  int moved = 0;
  int moved_still_observed = 0;
  // The largest distance of a feature of frame 6 from its point's projection, over the points
  // structure optimisation left where they were (it refines some after the outliers went).
  double max_error_px = 0;
};
OutlierRun trackWithMovedPoints(const RenderedDrive& d, int n, int pose_min_observations = 20) {
  const auto cam = std::make_shared<geometry::PinholeCamera>(d.options.camera);
  tracking::FrameHandlerOptions options;
  options.parameters = config::cnnSvoParameters();
  options.tracking_only = true;
  options.pose_min_observations = pose_min_observations;
  tracking::FrameHandler handler(cam, options, [&](const map::Frame& f) { return d.frames[size_t(f.id())].depth; });
  for (int i = 0; i < 6; ++i)
    EXPECT_NE(handler.addImage(d.frames[size_t(i)].image, 0.1 * i).result, tracking::FrameResult::Failure);
  const auto last = handler.lastFrame();
  std::vector<std::shared_ptr<map::MapPoint>> points;
  for (const map::Feature& f : last->features())
    if (f.point) points.push_back(f.point);
  const size_t count = n >= 0 ? size_t(n) : points.size() - size_t(-n);
  EXPECT_GE(points.size(), count);
  OutlierRun run;
  std::set<const map::MapPoint*> moved;
  std::mt19937 rng(5);
  std::uniform_real_distribution<double> direction(0, 2 * M_PI);
  for (size_t k = 0; k < count && k < points.size(); ++k) {
    map::MapPoint& p = *points[k];
    Vec3 c = last->T_cam_world() * p.position_world;
    const double a = direction(rng);
    c += 4.0 * c.z() / cam->fx() * Vec3(std::cos(a), std::sin(a), 0);
    p.position_world = last->T_cam_world().inverse() * c;
    moved.insert(&p);
  }
  run.moved = int(moved.size());
  run.report = handler.addImage(d.frames[6].image, 0.6);
  const auto frame = handler.lastFrame();
  for (const map::Feature& f : frame->features()) {
    if (!f.point) continue;
    run.moved_still_observed += int(moved.count(f.point.get()));
    if (f.point->last_structure_optim_frame == frame->id()) continue;
    const Vec2 px = cam->project(frame->T_cam_world() * f.point->position_world);
    run.max_error_px = std::max(run.max_error_px, (px - f.px).norm());
  }
  return run;
}

TEST(FrameHandlerTracking, PoseOptimisationDropsTheOutliersAndFailsWhenTooFewAreLeft) {
  const RenderedDrive d = test::renderDrive(7, 10.0);
  // 30 moved points among 100+: the frame tracks, most moved points are outliers, and every
  // feature the frame keeps lies within 2 px of its point (SVO resets an outlier's point
  // reference). (A moved point can still be kept where feature alignment settled near its
  // projection instead of on its texture: then it is within 2 px.)
  const OutlierRun some = trackWithMovedPoints(d, 30);
  EXPECT_NE(some.report.result, tracking::FrameResult::Failure) << some.report.failure;
  EXPECT_GE(some.report.outliers, 15);
  EXPECT_LT(some.moved_still_observed, 15);
  EXPECT_LE(some.max_error_px, 2.0 + 1e-9);
  std::printf("measured: %d moved, %d outliers, %d moved kept, max error %.2f px\n", some.moved,
              some.report.outliers, some.moved_still_observed, some.max_error_px);
  // All but 5 moved: pose optimisation keeps about 30 (moved points within 2 px of where they
  // matched count), fewer than a pose_min_observations of 40 asks, and the frame is lost there
  // (before the tracking-quality test, which would lose it too).
  const OutlierRun most = trackWithMovedPoints(d, -5, 40);
  std::printf("measured: %d moved, %d outliers, %d kept\n", most.moved, most.report.outliers,
              most.report.reprojected_matches);
  EXPECT_EQ(most.report.result, tracking::FrameResult::Failure);
  EXPECT_NE(most.report.failure.find("pose optimisation kept"), std::string::npos) << most.report.failure;
}

TEST(FrameHandlerInitialisation, AKltMapIsNeverRecoveredFromTheDepthPrior) {
  // SVO's KLT start gives the map an arbitrary scale (median depth 1); a recovery from the
  // network's metric depth after a loss would continue it at another scale. Lost on blank
  // frames, the tracker relocalises against the closest keyframe only: the depth prior is never
  // asked for.
  const RenderedDrive d = test::renderDrive(24, 10.0, "blank:14-16");
  const auto cam = std::make_shared<geometry::PinholeCamera>(d.options.camera);
  tracking::FrameHandlerOptions options;
  options.parameters = config::cnnSvoParameters();
  options.initialisation = tracking::Initialisation::KltHomography;
  int requests = 0;
  tracking::FrameHandler handler(cam, options, [&](const map::Frame& f) {
    ++requests;
    return d.frames[size_t(f.id())].depth;
  });
  int lost = 0;
  for (int i = 0; i < 24; ++i) lost += handler.addImage(d.frames[size_t(i)].image, 0.1 * i).result == tracking::FrameResult::Failure;
  std::printf("measured: %d frames lost, %zu keyframes\n", lost, handler.map().size());
  ASSERT_GE(handler.map().size(), 2u) << "the KLT start made a map";
  EXPECT_GE(lost, 3) << "the case this test is about: lost while blank";
  EXPECT_EQ(requests, 0);
}
