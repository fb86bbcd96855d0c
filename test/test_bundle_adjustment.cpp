// Local bundle adjustment (Ceres): perturbed keyframe poses and points converge back onto
// exact observations, fixed keyframes stay fixed, gross outliers are removed.
#include <gtest/gtest.h>

#include <algorithm>
#include <random>
#include <set>

#include "cnnsvo/mapping/bundle_adjustment.hpp"
#include "cnnsvo/mapping/mapper.hpp"
#include "cnnsvo/mapping/reprojection_cost.hpp"

using namespace cnnsvo;
using geometry::SE3;
using geometry::SO3;
using geometry::Vec2;
using geometry::Vec3;

namespace {

struct Scene {
  std::shared_ptr<geometry::PinholeCamera> camera =
      std::make_shared<geometry::PinholeCamera>(640, 480, 500, 500, 320, 240);
  map::Map map;
  std::vector<std::shared_ptr<map::Frame>> keyframes;
  std::vector<SE3> true_T_cam_world;
  std::vector<std::shared_ptr<map::MapPoint>> points;
  std::vector<Vec3> true_points;
  int observations = 0;
};

// `keyframes` keyframes 0.5 m apart along a gentle curve, 1000 points 5-30 m ahead, exact
// observations.
Scene makeScene(int keyframes = 7) {
  Scene s;
  std::mt19937 rng(7);
  std::uniform_real_distribution<double> ux(-8, 8), uy(-3, 2), uz(5, 30);
  for (int i = 0; i < 1000; ++i) {
    auto p = std::make_shared<map::MapPoint>();
    p->id = s.map.newPointId();
    p->position_world = Vec3(ux(rng), uy(rng), uz(rng));
    s.points.push_back(p);
    s.true_points.push_back(p->position_world);
  }
  const cv::Mat blank(480, 640, CV_8UC1, cv::Scalar(0));
  for (int k = 0; k < keyframes; ++k) {
    const SE3 T_world_cam(SO3::exp(Vec3(0.01 * k, 0.03 * k, 0)), Vec3(0.1 * k, 0.02 * k, 0.5 * k));
    auto kf = std::make_shared<map::Frame>(k, k, s.camera, blank, 1);
    kf->setPose(T_world_cam.inverse());
    for (const auto& p : s.points) {
      const Vec3 c = kf->T_cam_world() * p->position_world;
      if (c.z() <= 1) continue;
      const Vec2 px = s.camera->project(c);
      if (!s.camera->isInFrame(px)) continue;
      map::Feature& f = kf->addFeature(px, 0, 1);
      f.bearing = c.normalized();  // exact, not through the pixel rounding of anything
      f.point = p;
      ++s.observations;
    }
    s.map.addKeyframe(kf);
    s.keyframes.push_back(kf);
    s.true_T_cam_world.push_back(kf->T_cam_world());
  }
  return s;
}

std::vector<std::shared_ptr<map::Frame>> lastFive(const Scene& s) {
  return {s.keyframes.begin() + 2, s.keyframes.end()};
}

void perturb(Scene& s, unsigned seed) {
  std::mt19937 rng(seed);
  std::normal_distribution<double> n(0, 1);
  for (int k = 2; k < 7; ++k) {
    const SE3 d(SO3::exp(Vec3(n(rng), n(rng), n(rng)) * 0.005), Vec3(n(rng), n(rng), n(rng)) * 0.03);
    s.keyframes[size_t(k)]->setPose(d * s.keyframes[size_t(k)]->T_cam_world());
  }
  for (auto& p : s.points) p->position_world += Vec3(n(rng), n(rng), n(rng)) * 0.05;
}

// Every point, and the keyframes from `first` on, scaled by `factor` about keyframe 0's centre:
// a copy of the map that reprojects exactly where keyframe 0 and the scaled keyframes see it.
void scaleAboutKeyframe0(Scene& s, double factor, int first) {
  const Vec3 origin = s.keyframes[0]->cameraCentreWorld();
  for (auto& p : s.points) p->position_world = origin + factor * (p->position_world - origin);
  for (size_t k = size_t(first); k < s.keyframes.size(); ++k) {
    const SE3 T_world_cam = s.keyframes[k]->T_world_cam();
    s.keyframes[k]->setPose(SE3(T_world_cam.rotation(), origin + factor * (T_world_cam.translation() - origin)).inverse());
  }
}

// Features and observations agree both ways: every observation's feature holds its point, and
// every feature's point lists that feature among its observations.
void expectConsistent(const Scene& s) {
  for (const auto& p : s.points)
    for (const map::Observation& o : p->observations)
      EXPECT_EQ(o.keyframe->features()[size_t(o.feature)].point.get(), p.get()) << "point " << p->id;
  for (const auto& kf : s.keyframes) {
    if (!s.map.contains(kf.get())) continue;  // a keyframe the map dropped keeps its features
    for (int i = 0; i < int(kf->features().size()); ++i) {
      const auto& point = kf->features()[size_t(i)].point;
      if (!point) continue;
      const auto& obs = point->observations;
      EXPECT_TRUE(std::any_of(obs.begin(), obs.end(), [&](const map::Observation& o) {
        return o.keyframe == kf.get() && o.feature == i;
      })) << "keyframe " << kf->id() << " feature " << i;
    }
  }
}

}  // namespace

TEST(BundleAdjustment, PerturbedPosesAndPointsConvergeBackAndFixedKeyframesStayFixed) {
  Scene s = makeScene();
  perturb(s, 1);
  const SE3 fixed0 = s.keyframes[0]->T_cam_world(), fixed1 = s.keyframes[1]->T_cam_world();
  mapping::BundleAdjustmentOptions o;
  o.max_iterations = 30;
  o.outlier_px = 2.0;
  const auto r = mapping::localBundleAdjustment(lastFive(s), s.map, o);
  std::cout << r.optimized_keyframes << " keyframes, " << r.fixed_keyframes << " fixed, " << r.points
            << " points, " << r.residuals << " residuals; rms " << r.initial_rms_px << " -> "
            << r.final_rms_px << " px in " << r.iterations << " iterations, " << r.solve_ms << " ms\n";
  EXPECT_EQ(r.optimized_keyframes, 5);
  EXPECT_EQ(r.fixed_keyframes, 2);
  EXPECT_GT(r.initial_rms_px, 2.0);
  EXPECT_LT(r.final_rms_px, 1e-3);
  EXPECT_EQ(r.outliers_removed, 0);
  EXPECT_EQ(s.keyframes[0]->T_cam_world().matrix(), fixed0.matrix()) << "fixed keyframes untouched";
  EXPECT_EQ(s.keyframes[1]->T_cam_world().matrix(), fixed1.matrix());
  for (int k = 2; k < 7; ++k) {
    const SE3 d = s.keyframes[size_t(k)]->T_cam_world() * s.true_T_cam_world[size_t(k)].inverse();
    EXPECT_LT(d.translation().norm(), 1e-4) << "keyframe " << k;
    EXPECT_LT(d.rotation().angle(), 1e-5) << "keyframe " << k;
  }
  // Every point a core keyframe observes at least twice in all (points only the fixed keyframes
  // see are not part of the problem and keep their perturbation).
  double worst = 0;
  int checked = 0;
  for (size_t i = 0; i < s.points.size(); ++i) {
    const auto& obs = s.points[i]->observations;
    const bool in_core = std::any_of(obs.begin(), obs.end(), [](const map::Observation& o) {
      return o.keyframe->id() >= 2;
    });
    if (!in_core || obs.size() < 2) continue;
    ++checked;
    worst = std::max(worst, (s.points[i]->position_world - s.true_points[i]).norm());
  }
  EXPECT_GT(checked, 500);
  EXPECT_LT(worst, 1e-3);
}

TEST(BundleAdjustment, APointOneKeyframeObservesIsHeldWhereItIs) {
  // One observation constrains a point only to its ray: SVO's BA leaves such a point out of
  // the problem's variables, or it would slide along the ray for nothing (and move the poses
  // with it where its residual is robustified). Ten points only the newest keyframe sees, on
  // their rays from its true pose.
  Scene s = makeScene();
  const auto& newest = s.keyframes.back();
  std::vector<std::shared_ptr<map::MapPoint>> lone;
  for (int i = 0; i < 10; ++i) {
    auto p = std::make_shared<map::MapPoint>();
    p->id = s.map.newPointId();
    const Vec3 c(-2.0 + 0.4 * i, 0.5, 12.0 + i);
    p->position_world = newest->T_world_cam() * (c * (1.0 + 1.0 / c.norm()));
    map::Feature& f = newest->addFeature(s.camera->project(c), 0, 1);
    f.bearing = c.normalized();
    f.point = p;
    p->observations.push_back({newest.get(), int(newest->features().size()) - 1});
    lone.push_back(p);
  }
  std::vector<Vec3> before;
  for (const auto& p : lone) before.push_back(p->position_world);
  perturb(s, 2);  // the poses and the other points
  mapping::BundleAdjustmentOptions o;
  o.max_iterations = 30;
  const auto r = mapping::localBundleAdjustment(lastFive(s), s.map, o);
  EXPECT_GE(r.fixed_points, 10);
  EXPECT_LT(r.final_rms_px, 1e-3) << "the lone points' rays hold no error: they fit at any depth";
  for (size_t i = 0; i < lone.size(); ++i)
    EXPECT_EQ(lone[i]->position_world, before[i]) << "point " << i;
}

TEST(BundleAdjustment, TheCoreKeyframesAreThoseProjectingTheMostPointsNotTheNearest) {
  // SVO's setCoreKfs ranks the overlapping keyframes by the points its reprojector projected
  // from each into the new keyframe, each point once, for the nearest keyframe holding it.
  // Keyframes A, B, C at 0, 1, 2 m and the new one K at 2.5 m. K sees 20 points only A also
  // observes, 10 only B, 5 only C, and 16 both A and C: C is credited 21 (it is nearer than A),
  // A 20, B 10, so the core of 3 is K, C, A. By distance it would be K, C, B; by the points
  // each shares with K, K, A (36), C (21).
  const auto camera = std::make_shared<geometry::PinholeCamera>(640, 480, 500, 500, 320, 240);
  const cv::Mat blank(480, 640, CV_8UC1, cv::Scalar(0));
  map::Map map;
  const auto keyframeAt = [&](int id, double z) {
    auto kf = std::make_shared<map::Frame>(id, id, camera, blank, 1);
    kf->setPose(SE3(SO3(), Vec3(0, 0, z)).inverse());
    return kf;
  };
  const auto observe = [&](map::Frame& kf, const std::shared_ptr<map::MapPoint>& p) {
    const Vec3 c = kf.T_cam_world() * p->position_world;
    map::Feature& f = kf.addFeature(camera->project(c), 0, 1);
    f.bearing = c.normalized();
    f.point = p;
  };
  auto a = keyframeAt(0, 0.0), b = keyframeAt(1, 1.0), c = keyframeAt(2, 2.0), k = keyframeAt(3, 2.5);
  using Observers = std::vector<std::shared_ptr<map::Frame>>;
  int next = 0;
  for (const auto& [observers, count] : std::vector<std::pair<Observers, int>>{{{a}, 20}, {{b}, 10}, {{c}, 5}, {{a, c}, 16}})
    for (int i = 0; i < count; ++i, ++next) {
      auto p = std::make_shared<map::MapPoint>();
      p->id = map.newPointId();
      p->position_world = Vec3(-3.0 + 0.1 * next, -1.0 + 0.04 * next, 12.0);
      for (const auto& kf : observers) observe(*kf, p);
      observe(*k, p);
    }
  // 15 more points only B observes, which K would see 4 px from its left edge: inside the
  // reprojector's 8 px border they are not tried, so they do not count for B (25 would put it
  // first).
  for (int i = 0; i < 15; ++i) {
    auto p = std::make_shared<map::MapPoint>();
    p->id = map.newPointId();
    p->position_world = Vec3(9.5 * (4.0 - 320.0) / 500.0, -1.0 + 0.1 * i, 12.0);  // K is 9.5 m away
    observe(*b, p);
  }
  ASSERT_NEAR(camera->project(k->T_cam_world() * b->features().back().point->position_world).x(), 4.0, 1e-9);
  for (const auto& kf : {a, b, c, k}) map.addKeyframe(kf);
  const auto core = mapping::coreKeyframes(k, map, 3);
  ASSERT_EQ(core.size(), 3u);
  EXPECT_EQ(core[0], k);
  EXPECT_EQ(core[1], c);
  EXPECT_EQ(core[2], a);
  EXPECT_EQ(mapping::coreKeyframes(k, map, 10).size(), 4u) << "all there are";
  EXPECT_EQ(mapping::coreKeyframes(k, map, 10, 1).size(), 2u) << "from the nearest candidate only";
}

TEST(BundleAdjustment, TheFirstMapsTwoViewBundleAdjustmentHoldsOnlyTheFirstKeyframe) {
  // Issue 6 item 5: the first map's two keyframes are adjusted with the first held (the
  // depth prior's points fix the scale). The second starts 0.5 deg and 3 cm off, the points
  // exact: it comes back, the first stays where it was, bit for bit.
  Scene s = makeScene(2);
  const SE3 off(SO3::exp(Vec3(0.3, -0.8, 0.5).normalized() * (0.5 * M_PI / 180)), Vec3(0.02, -0.01, 0.02));
  s.keyframes[1]->setPose(off * s.true_T_cam_world[1]);
  mapping::BundleAdjustmentOptions o;
  o.max_iterations = 30;
  const auto r = mapping::localBundleAdjustment(s.keyframes, s.map, o);
  EXPECT_EQ(r.fixed_keyframes, 1);
  EXPECT_EQ(r.optimized_keyframes, 1);
  EXPECT_EQ(s.keyframes[0]->T_cam_world().matrix(), s.true_T_cam_world[0].matrix());
  const SE3 d = s.keyframes[1]->T_cam_world() * s.true_T_cam_world[1].inverse();
  EXPECT_LT(d.translation().norm(), 1e-4);
  EXPECT_LT(d.rotation().angle(), 1e-5);
}

TEST(BundleAdjustment, TheMapperAdjustsTheFirstMapAtItsSecondKeyframe) {
  // The mapping thread runs local BA from the map's second keyframe on (the two-view BA of the
  // first map), not only once three give it a core.
  Scene s = makeScene(2);
  s.keyframes[1]->setPose(SE3(SO3(), Vec3(0.02, 0, 0)) * s.true_T_cam_world[1]);
  mapping::Mapper mapper(s.map, mapping::MapperOptions{});
  mapper.keyframeAdded(s.keyframes[1]);
  EXPECT_EQ(mapper.stats().ba_runs, 1);
  EXPECT_LT((s.keyframes[1]->T_cam_world() * s.true_T_cam_world[1].inverse()).translation().norm(), 1e-4);
}

TEST(BundleAdjustment, TheMapperAdjustsNothingForAKeyframeTheMapNoLongerHolds) {
  // The threaded tracker restarted the first map while a keyframe's event was queued: the
  // keyframe left the map before the mapper saw it. Its event must not adjust the map it left
  // (keyframe 1, 2 cm off, stays where it is).
  Scene s = makeScene(3);
  s.keyframes[1]->setPose(SE3(SO3(), Vec3(0.02, 0, 0)) * s.true_T_cam_world[1]);
  const SE3 before = s.keyframes[1]->T_cam_world();
  s.map.removeKeyframe(s.keyframes[2].get());
  mapping::Mapper mapper(s.map, mapping::MapperOptions{});
  mapper.keyframeAdded(s.keyframes[2]);
  EXPECT_EQ(mapper.stats().ba_runs, 0);
  EXPECT_EQ(s.keyframes[1]->T_cam_world().matrix(), before.matrix());
  mapper.keyframeAdded(s.keyframes[1]);  // one the map holds: adjusted
  EXPECT_EQ(mapper.stats().ba_runs, 1);
}

TEST(BundleAdjustment, AMapOfFewKeyframesHoldsTheTwoOldestSoItsScaleCannotSlide) {
  // Four keyframes, all in the core, none observing from outside: the whole map, keyframe 0
  // excepted, starts 5 % too large (and a little noisy). One fixed pose would leave that scale
  // free (every scaled copy reprojects exactly); the two oldest held fixed bring it back.
  Scene s = makeScene(4);
  scaleAboutKeyframe0(s, 1.05, 1);
  std::mt19937 rng(3);
  std::normal_distribution<double> n(0, 0.02);
  for (auto& p : s.points) p->position_world += Vec3(n(rng), n(rng), n(rng));
  // The second oldest is held where it truly is (as the map's own two-view BA left it).
  s.keyframes[1]->setPose(s.true_T_cam_world[1]);
  mapping::BundleAdjustmentOptions o;
  o.max_iterations = 50;
  const auto r = mapping::localBundleAdjustment(s.keyframes, s.map, o);
  EXPECT_EQ(r.fixed_keyframes, 2);
  EXPECT_EQ(r.optimized_keyframes, 2);
  EXPECT_EQ(s.keyframes[1]->T_cam_world().matrix(), s.true_T_cam_world[1].matrix());
  for (int k = 2; k < 4; ++k) {
    const SE3 d = s.keyframes[size_t(k)]->T_cam_world() * s.true_T_cam_world[size_t(k)].inverse();
    EXPECT_LT(d.translation().norm(), 1e-4) << "keyframe " << k << ": the scale came back";
  }
}

TEST(BundleAdjustment, OneObserverOutsideTheCoreHoldsTheOldestCoreKeyframeToo) {
  // Keyframes 1-6 are the core, keyframe 0 alone observes from outside. The core and its
  // points start 5 % too large about keyframe 0's centre: keyframe 0's rays go through the
  // scaled points, so it holds no scale, and every scaled copy reprojects exactly. The oldest
  // core keyframe, held where it truly is, brings the scale back.
  Scene s = makeScene();
  scaleAboutKeyframe0(s, 1.05, 2);
  mapping::BundleAdjustmentOptions o;
  o.max_iterations = 50;
  const auto r = mapping::localBundleAdjustment({s.keyframes.begin() + 1, s.keyframes.end()}, s.map, o);
  EXPECT_EQ(r.fixed_keyframes, 2);
  EXPECT_EQ(r.optimized_keyframes, 5);
  EXPECT_EQ(s.keyframes[0]->T_cam_world().matrix(), s.true_T_cam_world[0].matrix());
  EXPECT_EQ(s.keyframes[1]->T_cam_world().matrix(), s.true_T_cam_world[1].matrix());
  for (int k = 2; k < 7; ++k) {
    const SE3 d = s.keyframes[size_t(k)]->T_cam_world() * s.true_T_cam_world[size_t(k)].inverse();
    EXPECT_LT(d.translation().norm(), 1e-4) << "keyframe " << k << ": the scale came back";
  }
}

namespace {

// Two keyframes after the scene's four, 0.5 m apart, with 200 points of their own (a depth-prior
// recovery's keyframe and the first frame tracked on it): points and the second keyframe 10 %
// too far from the first (the prior's scale error; the observations agree with either scale),
// and the second also sees `old_points` of the map's points where they truly are.
void addRecoveryIsland(Scene& s, int old_points) {
  const cv::Mat blank(480, 640, CV_8UC1, cv::Scalar(0));
  const SE3 T4_world_cam(SO3::exp(Vec3(0.04, 0.12, 0)), Vec3(0.4, 0.08, 2.0));
  const SE3 T5_world_cam(SO3::exp(Vec3(0.05, 0.15, 0)), Vec3(0.5, 0.10, 2.5));
  const Vec3 c4 = T4_world_cam.translation();
  std::mt19937 rng(11);
  std::uniform_real_distribution<double> ux(-8, 8), uy(-3, 2), uz(8, 30);
  std::vector<std::shared_ptr<map::MapPoint>> island;
  std::vector<Vec3> truth;
  for (int i = 0; i < 200; ++i) {
    auto p = std::make_shared<map::MapPoint>();
    p->id = s.map.newPointId();
    truth.push_back(T4_world_cam * Vec3(ux(rng), uy(rng), uz(rng)));
    p->position_world = c4 + 1.1 * (truth.back() - c4);
    island.push_back(p);
  }
  auto observe = [&](map::Frame& kf, const SE3& T_world_cam, const std::shared_ptr<map::MapPoint>& p,
                     const Vec3& p_true) {
    const Vec3 c = T_world_cam.inverse() * p_true;
    if (c.z() <= 1 || !s.camera->isInFrame(s.camera->project(c))) return;
    map::Feature& f = kf.addFeature(s.camera->project(c), 0, 1);
    f.bearing = c.normalized();
    f.point = p;
  };
  auto kf4 = std::make_shared<map::Frame>(4, 4, s.camera, blank, 1);
  auto kf5 = std::make_shared<map::Frame>(5, 5, s.camera, blank, 1);
  kf4->setPose(T4_world_cam.inverse());
  kf5->setPose(SE3(T5_world_cam.rotation(), c4 + 1.1 * (T5_world_cam.translation() - c4)).inverse());
  for (size_t i = 0; i < island.size(); ++i) {
    observe(*kf4, T4_world_cam, island[i], truth[i]);
    observe(*kf5, T5_world_cam, island[i], truth[i]);
  }
  int seen = 0;
  for (size_t i = 0; i < s.points.size() && seen < old_points; ++i) {
    const size_t before = kf5->features().size();
    observe(*kf5, T5_world_cam, s.points[i], s.true_points[i]);
    seen += int(kf5->features().size() - before);
  }
  for (const auto& kf : {kf4, kf5}) {
    s.map.addKeyframe(kf);
    s.keyframes.push_back(kf);
  }
}

}  // namespace

TEST(BundleAdjustment, KeyframesHoldingARecoverysGaugeStayFixed) {
  // A depth-prior recovery's keyframe and the first keyframe tracked on it hold the gauge of
  // the map that starts there: they stay where the recovery put them and only the points are
  // refined. Free, the seven old points alone decide the island's pose and scale: here they are
  // exact and pull it back by the prior's 10 %, while after a real loss they are a few matches
  // of the map the tracker just lost, and an SVO-prior drive's BA moved its recovered frame
  // 1.6 m along that near-free direction (docs/BENCHMARKS.md, eighth session).
  for (const bool hold : {true, false}) {
    Scene s = makeScene(4);
    addRecoveryIsland(s, 7);
    s.keyframes[4]->setHoldsGauge(hold);
    s.keyframes[5]->setHoldsGauge(hold);
    const SE3 T4 = s.keyframes[4]->T_cam_world(), T5 = s.keyframes[5]->T_cam_world();
    mapping::BundleAdjustmentOptions o;
    o.max_iterations = 30;
    const auto r = mapping::localBundleAdjustment(s.keyframes, s.map, o);
    const double moved = (s.keyframes[5]->cameraCentreWorld() - T5.inverse().translation()).norm();
    std::cout << (hold ? "held" : "free") << ": the island's second keyframe moved " << moved << " m, rms "
              << r.initial_rms_px << " -> " << r.final_rms_px << " px\n";
    if (hold) {
      EXPECT_EQ(r.fixed_keyframes, 4) << "keyframes 0, 1 and the island's two";
      EXPECT_EQ(r.optimized_keyframes, 2);
      EXPECT_EQ(s.keyframes[4]->T_cam_world().matrix(), T4.matrix());
      EXPECT_EQ(s.keyframes[5]->T_cam_world().matrix(), T5.matrix());
      EXPECT_LT(r.final_rms_px, r.initial_rms_px);
    } else {
      EXPECT_EQ(r.fixed_keyframes, 2);
      EXPECT_GT(moved, 0.02) << "the seven old points move the island's second keyframe";
    }
  }
}

TEST(BundleAdjustment, AnObservationIsAnOutlierBeyondLobaThreshPixelsAfterTheSolve) {
  // Exact observations but for some of keyframe 4's whose points all 7 keyframes see: 25 moved
  // by 1.8 px (inside loba_thresh's 2 px after the solve), 25 by 4 px (outside). Only the
  // second kind is removed. A limit of 2 px squared misread as px (1.41 px) or four times too
  // wide (8 px) fails one kind. (Seen from 5, a 4 px error can end 1.7 px off: the point takes
  // part of it.)
  Scene s = makeScene();
  auto& features = s.keyframes[4]->features();
  ASSERT_GT(features.size(), 200u);
  std::set<int> near, far;
  for (int i = 0; i < int(features.size()) && far.size() < 25; i += 4) {
    if (features[size_t(i)].point->observations.size() < 7) continue;  // fewer rays share the error more
    const bool is_near = near.size() < 25;
    const Vec2 px = s.camera->project(features[size_t(i)].bearing) + (is_near ? Vec2(1.8, 0) : Vec2(0, -4.0));
    features[size_t(i)].bearing = s.camera->unproject(px);
    (is_near ? near : far).insert(i);
  }
  ASSERT_EQ(far.size(), 25u);
  const auto r = mapping::localBundleAdjustment(lastFive(s), s.map, mapping::BundleAdjustmentOptions{});
  int near_removed = 0, far_removed = 0;
  for (int i : near) near_removed += !features[size_t(i)].point;
  for (int i : far) far_removed += !features[size_t(i)].point;
  std::cout << "removed " << near_removed << " of 25 moved 1.8 px, " << far_removed << " of 25 moved 4 px, "
            << r.outliers_removed << " in all\n";
  EXPECT_EQ(near_removed, 0);
  EXPECT_EQ(far_removed, 25);
  EXPECT_EQ(r.outliers_removed, 25);
}

TEST(BundleAdjustment, GrossOutliersAreRemovedAndTheRestStillConverges) {
  Scene s = makeScene();
  // 2 % of the observations in the core keyframes moved by 15 px.
  std::mt19937 rng(3);
  std::set<std::pair<int, int>> corrupted;
  for (int k = 2; k < 7; ++k) {
    auto& features = s.keyframes[size_t(k)]->features();
    for (int i = 0; i < int(features.size()); ++i)
      if (rng() % 50 == 0) {
        const Vec2 px = s.camera->project(features[size_t(i)].bearing) + Vec2(15, -5);
        features[size_t(i)].bearing = s.camera->unproject(px);
        corrupted.insert({k, i});
      }
  }
  perturb(s, 2);
  mapping::BundleAdjustmentOptions o;
  o.max_iterations = 30;
  std::vector<size_t> observations_before;
  for (const auto& p : s.points) observations_before.push_back(p->observations.size());
  const auto r = mapping::localBundleAdjustment(lastFive(s), s.map, o);
  // A point that lost observations is deleted once fewer than two are left (SVO
  // removePtFrameRef), and only then.
  int deleted = 0;
  for (size_t i = 0; i < s.points.size(); ++i) {
    const auto& p = *s.points[i];
    if (p.observations.size() == observations_before[i]) continue;
    EXPECT_EQ(p.type == map::PointType::Deleted, p.observations.size() < 2) << "point " << i;
    deleted += p.type == map::PointType::Deleted;
  }
  std::cout << deleted << " points deleted\n";
  int removed_corrupted = 0, removed_clean = 0;
  for (int k = 2; k < 7; ++k) {
    const auto& features = s.keyframes[size_t(k)]->features();
    for (int i = 0; i < int(features.size()); ++i)
      if (!features[size_t(i)].point) (corrupted.count({k, i}) ? removed_corrupted : removed_clean)++;
  }
  std::cout << corrupted.size() << " corrupted, removed " << removed_corrupted << " of them and "
            << removed_clean << " clean ones\n";
  EXPECT_GE(removed_corrupted, int(0.9 * double(corrupted.size())));
  EXPECT_LE(removed_clean, int(0.01 * s.observations));
  EXPECT_EQ(r.outliers_removed, removed_corrupted + removed_clean);
  expectConsistent(s);
  for (int k = 2; k < 7; ++k) {
    const SE3 d = s.keyframes[size_t(k)]->T_cam_world() * s.true_T_cam_world[size_t(k)].inverse();
    EXPECT_LT(d.translation().norm(), 5e-3) << "keyframe " << k;
  }
}

TEST(BundleAdjustment, TheHuberLossKeepsGrossOutliersFromPullingThePoses) {
  // The same scene with 2 % of the core keyframes' observations moved 15 px, adjusted with the
  // Huber loss at 2 px and with a width no residual reaches (a squared loss): the squared loss
  // lets the outliers pull the poses, so its worst keyframe is clearly farther from the truth.
  // (Both remove the outliers afterwards; the poses are solved before that.)
  const auto worstTranslationError = [](double huber_px) {
    Scene s = makeScene();
    std::mt19937 rng(3);
    for (int k = 2; k < 7; ++k)
      for (auto& feature : s.keyframes[size_t(k)]->features())
        if (rng() % 50 == 0) feature.bearing = s.camera->unproject(s.camera->project(feature.bearing) + Vec2(15, -5));
    perturb(s, 2);
    mapping::BundleAdjustmentOptions o;
    o.max_iterations = 30;
    o.huber_px = huber_px;
    mapping::localBundleAdjustment(lastFive(s), s.map, o);
    double worst = 0;
    for (int k = 2; k < 7; ++k)
      worst = std::max(worst, (s.keyframes[size_t(k)]->T_cam_world() * s.true_T_cam_world[size_t(k)].inverse())
                                  .translation()
                                  .norm());
    return worst;
  };
  const double huber = worstTranslationError(2.0), squared = worstTranslationError(1e9);
  std::cout << "worst keyframe translation error: Huber " << huber << " m, squared loss " << squared << " m\n";
  EXPECT_LT(huber, 5e-3);
  EXPECT_GT(squared, 2 * huber);
}

TEST(ReprojectionCost, AnalyticJacobiansEqualAutomaticDifferentiation) {
  // Random poses (rotations up to 2 rad, and near zero where the series is used) and points in
  // front of the camera: the analytic Jacobians against Ceres' automatic differentiation of the
  // same error.
  std::mt19937 rng(4);
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  for (int k = 0; k < 200; ++k) {
    const double angle = k % 10 == 0 ? 1e-6 * u(rng) : 2.0 * u(rng);
    const Vec3 axis = Vec3(u(rng), u(rng), u(rng)).normalized();
    const Vec3 w = axis * angle, t(u(rng), u(rng), u(rng));
    const SE3 T(SO3::exp(w), t);
    const Vec3 p_cam(3 * u(rng), 2 * u(rng), 4 + 6 * std::abs(u(rng)));
    const Vec3 X = T.inverse() * p_cam;
    const geometry::Vec2 obs(p_cam.x() / p_cam.z() + 0.01 * u(rng), p_cam.y() / p_cam.z() + 0.01 * u(rng));
    double pose[6] = {w.x(), w.y(), w.z(), t.x(), t.y(), t.z()}, point[3] = {X.x(), X.y(), X.z()};
    const double* params[2] = {pose, point};
    double r_analytic[2], r_auto[2], Ja_pose[12], Ja_point[6], Jd_pose[12], Jd_point[6];
    double* Ja[2] = {Ja_pose, Ja_point};
    double* Jd[2] = {Jd_pose, Jd_point};
    ceres::AutoDiffCostFunction<mapping::ReprojectionError, 2, 6, 3> automatic(
        new mapping::ReprojectionError(obs, 718.0));
    automatic.Evaluate(params, r_auto, Jd);
    // The cost alone, with its pose's terms shared, and with shared terms of another pose
    // (stale: the cost must not use them).
    mapping::PoseTerms shared, stale;
    shared.computeFor(pose);
    const double other[6] = {w.x() + 0.1, w.y(), w.z(), 0, 0, 0};
    stale.computeFor(other);
    const mapping::PoseTerms* const cases[] = {nullptr, &shared, &stale};
    for (const mapping::PoseTerms* terms : cases) {
      std::fill(std::begin(Ja_pose), std::end(Ja_pose), std::nan(""));  // unwritten: fails
      std::fill(std::begin(Ja_point), std::end(Ja_point), std::nan(""));
      mapping::ReprojectionCost(obs, 718.0, terms).Evaluate(params, r_analytic, Ja);
      for (int i = 0; i < 2; ++i) EXPECT_NEAR(r_analytic[i], r_auto[i], 1e-9);
      for (int i = 0; i < 12; ++i) EXPECT_NEAR(Ja_pose[i], Jd_pose[i], 1e-6 * (1 + std::abs(Jd_pose[i]))) << k << " " << i;
      for (int i = 0; i < 6; ++i) EXPECT_NEAR(Ja_point[i], Jd_point[i], 1e-9 * (1 + std::abs(Jd_point[i]))) << k << " " << i;
    }
  }
}

TEST(ReprojectionCost, ReadsTheSharedTermsWhenTheyAreForItsPose) {
  // Shared terms for the pose being evaluated are used as they are: poisoned ones (a rotation
  // of zeros) change the residual, which shows the cost reads them and computes nothing itself.
  const double pose[6] = {0.1, -0.2, 0.05, 0.3, 0.1, 0.2}, point[3] = {1.0, -0.5, 6.0};
  const double* params[2] = {pose, point};
  mapping::PoseTerms terms;
  terms.computeFor(pose);
  double r_right[2], r_poisoned[2];
  mapping::ReprojectionCost(geometry::Vec2(0.1, 0.0), 718.0, &terms).Evaluate(params, r_right, nullptr);
  terms.R.setZero();
  mapping::ReprojectionCost(geometry::Vec2(0.1, 0.0), 718.0, &terms).Evaluate(params, r_poisoned, nullptr);
  const double tx = 0.3 / 0.2, ty = 0.1 / 0.2;  // p = t when R = 0
  EXPECT_NEAR(r_poisoned[0], 718.0 * (tx - 0.1), 1e-9);
  EXPECT_NEAR(r_poisoned[1], 718.0 * ty, 1e-9);
  EXPECT_GT(std::abs(r_right[0] - r_poisoned[0]), 1.0);
}

TEST(BundleAdjustment, HeldKeyframesAreHeldInTheSolveNotOnlyInTheWriteBack) {
  // The two keyframes outside the core are put 5 cm off their true relative pose: held, they
  // leave the exact observations a residual no pose of the core can remove; were they free,
  // Ceres would move them back and the error would vanish.
  Scene s = makeScene();
  s.keyframes[1]->setPose(SE3(SO3(), Vec3(0.05, 0, 0)) * s.keyframes[1]->T_cam_world());
  const SE3 held0 = s.keyframes[0]->T_cam_world(), held1 = s.keyframes[1]->T_cam_world();
  mapping::BundleAdjustmentOptions o;
  o.max_iterations = 30;
  o.outlier_px = 1e9;  // keep every observation: the residual is the point
  const auto r = mapping::localBundleAdjustment(lastFive(s), s.map, o);
  std::cout << "rms " << r.initial_rms_px << " -> " << r.final_rms_px << " px\n";
  EXPECT_EQ(r.fixed_keyframes, 2);
  EXPECT_GT(r.final_rms_px, 0.05) << "the held keyframes' offset stays in the residuals";
  EXPECT_EQ(s.keyframes[0]->T_cam_world().matrix(), held0.matrix());
  EXPECT_EQ(s.keyframes[1]->T_cam_world().matrix(), held1.matrix());
}

TEST(BundleAdjustment, APointBehindACameraLosesThoseObservations) {
  // A point mirrored through keyframe 4's centre reprojects there onto its own pixel (a zero
  // error) while it lies behind the camera. No observation of a point behind its keyframe may
  // survive, and a point left with fewer than two is deleted.
  Scene s = makeScene();
  const auto& kf4 = s.keyframes[4];
  std::shared_ptr<map::MapPoint> mirrored;
  for (const map::Feature& f : kf4->features())
    if (f.point && f.point->observations.size() >= 5) { mirrored = f.point; break; }
  ASSERT_TRUE(mirrored);
  const Vec3 centre = kf4->T_world_cam().translation();
  mirrored->position_world = centre - (mirrored->position_world - centre);
  mapping::BundleAdjustmentOptions o;
  o.max_iterations = 30;
  const auto r = mapping::localBundleAdjustment(lastFive(s), s.map, o);
  EXPECT_GE(r.outliers_removed, 5);
  EXPECT_EQ(mirrored->type, map::PointType::Deleted);
  for (const auto& p : s.points)
    for (const map::Observation& ob : p->observations)
      EXPECT_GT((ob.keyframe->T_cam_world() * p->position_world).z(), 0)
          << "point " << p->id << " behind keyframe " << ob.keyframe->id();
  expectConsistent(s);
  EXPECT_LT(r.final_rms_px, 1e-3) << "the other points are untouched by it";
}

TEST(BundleAdjustment, APointLeftWithOneObservationIsDeleted) {
  // A point only keyframes 3 and 4 observe, moved along keyframe 3's ray to 0.3 m from its
  // centre: exact in keyframe 3, behind keyframe 4 (0.5 m ahead). Keyframe 4's observation
  // goes; the one left cannot place the point, so it is deleted (SVO removePtFrameRef).
  Scene s = makeScene();
  const auto &kf3 = s.keyframes[3], &kf4 = s.keyframes[4];
  std::shared_ptr<map::MapPoint> point;
  int feature3 = -1;
  for (int i = 0; i < int(kf3->features().size()); ++i) {
    const auto& p = kf3->features()[size_t(i)].point;
    const auto& obs = p->observations;
    if (std::any_of(obs.begin(), obs.end(), [&](const map::Observation& o) { return o.keyframe == kf4.get(); })) {
      point = p;
      feature3 = i;
      break;
    }
  }
  ASSERT_TRUE(point);
  for (const auto& kf : s.keyframes) {
    if (kf == kf3 || kf == kf4) continue;
    for (map::Feature& f : kf->features())
      if (f.point == point) {
        f.point.reset();
        point->removeObservation(kf.get());
      }
  }
  ASSERT_EQ(point->observations.size(), 2u);
  point->position_world = kf3->T_world_cam() * (0.3 * kf3->features()[size_t(feature3)].bearing.normalized());
  ASSERT_LT((kf4->T_cam_world() * point->position_world).z(), 0);
  const auto r = mapping::localBundleAdjustment(lastFive(s), s.map, mapping::BundleAdjustmentOptions{});
  EXPECT_EQ(r.outliers_removed, 1);
  ASSERT_EQ(point->observations.size(), 1u);
  EXPECT_EQ(point->observations[0].keyframe, kf3.get());
  EXPECT_EQ(point->type, map::PointType::Deleted);
  expectConsistent(s);
}

TEST(ReprojectionCost, APointAtOrBehindTheCameraHasNoResidual) {
  // Its mirror image through the centre reprojects onto the same pixel: both forms refuse it,
  // so Ceres rejects a step that would put a point there.
  const double pose[6] = {0, 0, 0, 0, 0, 0};
  const mapping::ReprojectionCost cost(Vec2(0.1, 0.2), 500);
  const mapping::ReprojectionError error(Vec2(0.1, 0.2), 500);
  double residual[2];
  for (const Vec3& X : {Vec3(0.1, 0.2, 1.0), Vec3(-0.1, -0.2, -1.0), Vec3(0.1, 0.2, 0.0)}) {
    const double* parameters[2] = {pose, X.data()};
    const bool in_front = X.z() > 0;
    EXPECT_EQ(cost.Evaluate(parameters, residual, nullptr), in_front) << X.transpose();
    EXPECT_EQ(error(pose, X.data(), residual), in_front) << X.transpose();
  }
}

TEST(BundleAdjustment, TheWriteBackRespectsWhatTheTrackerChangedDuringTheSolve) {
  // The mapper solves without the map's lock: meanwhile the tracker may drop a core keyframe
  // (the map's size limit) and delete a point (its reprojection failures). The write-back then
  // leaves both alone and removes only outliers that are still observations.
  Scene s = makeScene();
  for (const int k : {3, 6}) {  // gross outliers in keyframe 3 and in keyframe 6, dropped below
    auto& features = s.keyframes[size_t(k)]->features();
    for (int i = 0; i < int(features.size()); i += 40)
      features[size_t(i)].bearing = s.camera->unproject(s.camera->project(features[size_t(i)].bearing) + Vec2(15, -5));
  }
  perturb(s, 4);
  mapping::BundleAdjustmentOptions o;
  o.max_iterations = 30;
  mapping::LocalBundleAdjustment ba(lastFive(s), s.map, o);
  ba.solve();
  // The tracker's turn.
  const auto dropped = s.keyframes[6];
  const SE3 dropped_pose = dropped->T_cam_world();
  s.map.removeKeyframe(dropped.get());
  std::shared_ptr<map::MapPoint> deleted;
  for (const map::Feature& f : s.keyframes[4]->features())
    if (f.point && f.point->observations.size() >= 3) { deleted = f.point; break; }
  ASSERT_TRUE(deleted);
  deleted->type = map::PointType::Deleted;
  const Vec3 deleted_at = deleted->position_world;
  // And refines another point (structure optimisation): BA's step is added to where it is now.
  std::shared_ptr<map::MapPoint> refined;
  for (const map::Feature& f : s.keyframes[5]->features())
    if (f.point && f.point != deleted && f.point->observations.size() >= 3) { refined = f.point; break; }
  ASSERT_TRUE(refined);
  const Vec3 read_at = refined->position_world, nudge(0.05, -0.05, 0.1);
  refined->position_world += nudge;
  const auto r = ba.writeBack(s.map);
  EXPECT_EQ(dropped->T_cam_world().matrix(), dropped_pose.matrix()) << "a keyframe the map dropped is not written";
  EXPECT_EQ(deleted->position_world, deleted_at) << "a deleted point is not moved";
  // Its true position plus the tracker's nudge: BA moved it from read_at to the truth.
  const size_t refined_index = size_t(std::find(s.points.begin(), s.points.end(), refined) - s.points.begin());
  // (BA brings this problem's points to within about 1 cm of the truth; the nudge is 12 cm.)
  EXPECT_LT((refined->position_world - (s.true_points[refined_index] + nudge)).norm(), 0.03)
      << "BA's step on top of the tracker's refinement (read at " << read_at.transpose() << ")";
  for (int k = 2; k < 6; ++k) {
    const SE3 d = s.keyframes[size_t(k)]->T_cam_world() * s.true_T_cam_world[size_t(k)].inverse();
    EXPECT_LT(d.translation().norm(), 5e-3) << "keyframe " << k << " is written";
  }
  EXPECT_GT(r.outliers_removed, 5);
  int removed_in_3 = 0;
  for (const map::Feature& f : s.keyframes[3]->features()) removed_in_3 += !f.point;
  EXPECT_GE(r.outliers_removed, removed_in_3);
  for (const map::Feature& f : dropped->features())
    EXPECT_TRUE(f.point) << "the dropped keyframe's outliers are not the write-back's to remove";
  expectConsistent(s);
}
