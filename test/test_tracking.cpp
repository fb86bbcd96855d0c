// Tracking front end on rendered frames with exact poses and depth.
#include <gtest/gtest.h>

#include "cnnsvo/image/feature_detection.hpp"
#include "cnnsvo/statistics.hpp"
#include "cnnsvo/synth/image_formation.hpp"
#include "cnnsvo/synth/renderer.hpp"
#include "cnnsvo/synth/parametric_path.hpp"
#include "cnnsvo/synth/synthetic_drive.hpp"
#include "cnnsvo/tracking/matcher.hpp"
#include "cnnsvo/tracking/sparse_image_alignment.hpp"

using namespace cnnsvo;
using geometry::SE3;
using geometry::SO3;
using geometry::Vec3;

namespace {
// Two consecutive frames of a rendered drive (no sensor noise) and their true poses.
struct FramePair {
  std::shared_ptr<geometry::PinholeCamera> camera;
  std::unique_ptr<map::Frame> ref, cur;
  SE3 T_cur_ref_true;
};

// The pair from two rendered views with their true poses; the reference's features get points
// from the exact depth of their pixel.
FramePair pairFromViews(const geometry::PinholeCamera& camera, const synth::DriveFrame& a,
                        const synth::DriveFrame& b, const SE3& T_world_ref, const SE3& T_world_cur) {
  FramePair p;
  p.camera = std::make_shared<geometry::PinholeCamera>(camera);
  p.ref = std::make_unique<map::Frame>(0, 0.0, p.camera, a.image, 5);
  p.cur = std::make_unique<map::Frame>(1, 0.1, p.camera, b.image, 5);
  p.ref->setPose(T_world_ref.inverse());
  p.T_cur_ref_true = T_world_cur.inverse() * T_world_ref;
  image::DetectorOptions d;
  const image::FeatureGrid grid(camera.width(), camera.height(), d.cell_size);
  int id = 0;
  for (const auto& c : image::detectFeatures(p.ref->pyramid(), d, grid)) {
    const float z = a.depth.at<float>(int(c.px.y()), int(c.px.x()));
    if (!std::isfinite(z)) continue;
    map::Feature& f = p.ref->addFeature(c.px, c.level, c.score);
    auto point = std::make_shared<map::MapPoint>();
    point->id = id++;
    point->position_world = T_world_ref * (f.bearing * (z / f.bearing.z()));
    f.point = point;
  }
  return p;
}

// No sensor noise and no vignetting: brightness constancy holds up to quantisation.
synth::ImageFormationOptions exactFormation() {
  synth::ImageFormationOptions f;
  f.noise_sigma = 0;
  f.vignetting = 0;
  return f;
}

FramePair renderPair(int width, int height, int ref_index) {
  synth::DriveOptions o;
  o.camera = synth::kittiLikeCamera(width, height);
  synth::PathOptions path;
  path.frames = ref_index + 2;
  o.poses = synth::makeParametricPath(path);
  o.formation = exactFormation();
  const synth::SyntheticDrive drive(o);
  return pairFromViews(o.camera, drive.render(ref_index), drive.render(ref_index + 1),
                       o.poses[size_t(ref_index)], o.poses[size_t(ref_index + 1)]);
}

// A textured rectangle in front of the first camera (world = that camera: x right, y down).
synth::Surface wall(Vec3 origin, Vec3 axis_s, Vec3 axis_t, double length_s, double length_t,
                    synth::Material material, std::uint32_t texture_seed) {
  synth::Surface s;
  s.origin = origin;
  s.axis_s = axis_s.normalized();
  s.axis_t = axis_t.normalized();
  s.length_s = length_s;
  s.length_t = length_t;
  s.material = material;
  s.texture_seed = texture_seed;
  return s;
}

// A room at the scale of issue 5's perturbation: with walls about 3 m away, 5 cm of translation
// moves the image as far as 1 degree of rotation does (12 px), where at the drive's 10-20 m the
// translation is the smaller part. Brick walls 1.5 m to the sides and 3 m ahead, a paved floor
// 1.2 m below, a car's side 1.8 m ahead on the right; `texture_seed` varies the walls. The camera
// steps 10 cm forward and 3 cm left and turns by 1 degree.
FramePair renderRoomPair(int width, int height, std::uint32_t texture_seed) {
  using synth::Material;
  synth::StreetScene room;
  const Vec3 x(1, 0, 0), y(0, 1, 0), z(0, 0, 1);
  const std::uint32_t s = texture_seed;
  room.surfaces = {
      wall(Vec3(-1.5, -1.5, 3.0), x, y, 3.0, 2.7, Material::Facade, s + 1),
      wall(Vec3(-1.5, -1.5, -0.5), z, y, 3.5, 2.7, Material::Facade, s + 2),
      wall(Vec3(1.5, -1.5, -0.5), z, y, 3.5, 2.7, Material::Facade, s + 3),
      wall(Vec3(-1.5, 1.2, -0.5), x, z, 3.0, 3.5, Material::Sidewalk, s + 4),
      wall(Vec3(0.6, -0.2, 1.8), z, y, 1.0, 1.4, Material::CarBody, s + 5),
  };
  const geometry::PinholeCamera camera = synth::kittiLikeCamera(width, height);
  const SE3 T_world_ref;
  const SE3 T_world_cur(SO3::exp(Vec3(0, 1, 0) * (1.0 * M_PI / 180.0)), Vec3(-0.03, 0.0, 0.10));
  const auto view = [&](const SE3& T_world_cam, int frame) {
    const synth::RenderedView v = synth::renderView(room, camera, T_world_cam);
    return synth::DriveFrame{synth::formImage(v.radiance, camera, frame, 1, exactFormation()), v.depth};
  };
  return pairFromViews(camera, view(T_world_ref, 0), view(T_world_cur, 1), T_world_ref, T_world_cur);
}

// A pair whose images agree at the true pose on every level the alignment uses. Three
// fronto-parallel layers 8, 4 and 2 m ahead (a facade and trees, a car's side, a trunk); the
// camera steps sideways by far_shift_px * 8 m / f, which moves the layers' images by
// far_shift_px, twice and four times that. With far_shift_px = 16 (one level-4 pixel) every
// layer moves by whole pixels on levels 0-4, so the 2x2 box pyramid of the second view is the
// first's shifted pixel for pixel, bilinear sampling at the true projection gives back the
// reference patch, and the cost's optimum is the true pose (but for the patches where a nearer
// layer uncovers a farther one). Any other step puts the coarse levels at another sub-pixel
// phase, whose resampling changes the patches: that is the limit of the drive and room pairs.
FramePair renderLayeredPair(std::uint32_t texture_seed, double far_shift_px) {
  using synth::Material;
  const Vec3 x(1, 0, 0), y(0, 1, 0);
  const std::uint32_t s = texture_seed;
  synth::StreetScene layers;
  layers.surfaces = {
      wall(Vec3(-12, -4, 8.0), x, y, 8.0, 8.0, Material::Facade, s + 1),
      wall(Vec3(-4, -4, 8.0), x, y, 8.0, 8.0, Material::Leaves, s + 2),
      wall(Vec3(4, -4, 8.0), x, y, 8.0, 8.0, Material::Facade, s + 3),
      wall(Vec3(-1.0, -0.6, 4.0), x, y, 2.0, 1.2, Material::CarBody, s + 4),
      wall(Vec3(-3.0, -0.3, 2.0), x, y, 0.8, 0.6, Material::Trunk, s + 5),
  };
  const geometry::PinholeCamera camera = synth::kittiLikeCamera(1241, 376);
  const SE3 T_world_ref;
  const SE3 T_world_cur(SO3(), Vec3(far_shift_px * 8.0 / camera.fx(), 0.0, 0.0));
  const auto view = [&](const SE3& T_world_cam, int frame) {
    const synth::RenderedView v = synth::renderView(layers, camera, T_world_cam);
    return synth::DriveFrame{synth::formImage(v.radiance, camera, frame, 1, exactFormation()), v.depth};
  };
  return pairFromViews(camera, view(T_world_ref, 0), view(T_world_cur, 1), T_world_ref, T_world_cur);
}

double translationError(const SE3& a, const SE3& b) { return (a.inverse() * b).translation().norm(); }
double rotationErrorDeg(const SE3& a, const SE3& b) {
  return (a.inverse() * b).rotation().angle() * 180.0 / M_PI;
}

// Issue 5's start: 5 cm and 1 degree away from the true relative pose.
SE3 issuePerturbation() {
  return SE3(SO3::exp(Vec3(0.3, -0.8, 0.5).normalized() * (1.0 * M_PI / 180.0)),
             Vec3(0.6, 0.2, -0.77).normalized() * 0.05);
}
SE3 perturbedStart(const FramePair& p) { return issuePerturbation() * p.T_cur_ref_true; }

// Sparse alignment of the pair's reference to `cur` (the pair's current frame, or an altered
// copy of it) from perturbedStart, 30 iterations per level (SVO 1.0's).
tracking::SparseAlignmentResult alignFromPerturbedStart(const FramePair& p, const map::Frame& cur,
                                                        tracking::SparseAlignmentOptions o = {}) {
  o.max_iterations = 30;
  return tracking::SparseImageAligner(o).align(*p.ref, cur, perturbedStart(p));
}
tracking::SparseAlignmentResult alignFromPerturbedStart(const FramePair& p,
                                                        tracking::SparseAlignmentOptions o = {}) {
  return alignFromPerturbedStart(p, *p.cur, o);
}
}  // namespace

TEST(SparseImageAlignment, SolverConvergesExactlyOnAnIdenticalImage) {
  // The current image is the reference image: the optimum is the identity, whatever the
  // renderer's imperfections. From the acceptance's 5 cm and 1 degree the solver must get there.
  FramePair p = renderPair(1241, 376, 30);
  const map::Frame same(2, 0.2, p.camera, p.ref->image(0), 5);
  tracking::SparseAlignmentOptions o;
  o.max_iterations = 30;
  const auto result = tracking::SparseImageAligner(o).align(*p.ref, same, issuePerturbation());
  EXPECT_LT(result.T_cur_ref.translation().norm(), 1e-6);
  EXPECT_LT(result.T_cur_ref.rotation().angle() * 180 / M_PI, 1e-6);
}

TEST(SparseImageAlignment, ConvergesFromAPerturbedPoseOnAKittiLikeFramePair) {
  // Consecutive frames of a drive at 10 m/s and 10 Hz (1 m apart), exact depth, no noise.
  FramePair p = renderPair(1241, 376, 30);
  ASSERT_GT(p.ref->features().size(), 100u);
  ASSERT_NEAR(translationError(perturbedStart(p), p.T_cur_ref_true), 0.05, 0.02);
  const auto result = alignFromPerturbedStart(p);
  std::cout << "features " << result.features_used << ", iterations " << result.iterations
            << ", rms " << result.final_rms << ", error "
            << translationError(result.T_cur_ref, p.T_cur_ref_true) * 1000 << " mm, "
            << rotationErrorDeg(result.T_cur_ref, p.T_cur_ref_true) << " deg\n";
  EXPECT_GT(result.features_used, 100);
  // Measured 8.4 mm and 0.013 deg (the acceptance's 1 mm holds where the patches agree at the
  // true pose: ConvergesToUnderAMillimetreWhereThePatchesAgreeAtTheTruePose). Not from the step: at 10 cm steps
  // the error stays 2.0-7.8 mm, and started at the true pose the alignment walks as far away,
  // so it is where the cost of bilinearly sampled 4x4 patches on levels 4..2 is lowest (their
  // residual at the true pose is 3.3 grey levels rms at level 2 for a 10 cm step;
  // docs/BENCHMARKS.md, tenth session). In rooms 1.5-3 m deep the same alignment is 1.1 mm off
  // (AtRoomDepthsTheErrorIsAboutAMillimetre). Feature alignment and pose optimisation refine further.
  EXPECT_LT(translationError(result.T_cur_ref, p.T_cur_ref_true), 0.01);
  EXPECT_LT(rotationErrorDeg(result.T_cur_ref, p.T_cur_ref_true), 0.05);
}

TEST(SparseImageAlignment, ConvergesToUnderAMillimetreWhereThePatchesAgreeAtTheTruePose) {
  // Issue 5's acceptance, on a pair whose cost has its optimum at the true pose: the layered
  // scene stepped sideways by whole level-4 pixels (renderLayeredPair). From 5 cm and 1 degree
  // away the solver must come to under 1 mm and 0.05 degrees. Measured 0.25-0.51 mm and
  // 0.0014-0.0026 deg over these texture seeds (151-179 features). For comparison (printed, not
  // asserted: a better pyramid would lower it) the same scene stepped by 10 px, half a level-2
  // pixel: 0.80-2.65 mm.
  for (std::uint32_t seed : {0u, 10u, 20u}) {
    const FramePair whole = renderLayeredPair(seed, 16.0);
    const auto result = alignFromPerturbedStart(whole);
    const double mm = translationError(result.T_cur_ref, whole.T_cur_ref_true) * 1000;
    const double deg = rotationErrorDeg(result.T_cur_ref, whole.T_cur_ref_true);
    const FramePair half = renderLayeredPair(seed, 10.0);
    const auto control = alignFromPerturbedStart(half);
    std::cout << "texture " << seed << ": " << result.features_used << " features, " << mm << " mm, "
              << deg << " deg; stepped by half a level-2 pixel: "
              << translationError(control.T_cur_ref, half.T_cur_ref_true) * 1000 << " mm\n";
    EXPECT_GT(result.features_used, 120);
    EXPECT_LT(mm, 1.0);
    EXPECT_LT(deg, 0.05);
  }
}

TEST(SparseImageAlignment, AtRoomDepthsTheErrorIsAboutAMillimetre) {
  // The same alignment (levels 4..2, the perturbed start above) in nine rooms 1.5-3 m deep:
  // what is 8 mm at the drive's depths should be about a millimetre here if the error is the
  // image's (a fraction of a pixel) and not the solver's. Measured: 0.56-5.3 mm, median 1.13 mm,
  // 0.015-0.09 deg, eight of nine under 0.05 deg (docs/BENCHMARKS.md, eleventh session).
  std::vector<double> mm, deg;
  for (std::uint32_t seed = 0; seed <= 80; seed += 10) {
    FramePair p = renderRoomPair(1241, 376, seed);
    const auto result = alignFromPerturbedStart(p);
    mm.push_back(translationError(result.T_cur_ref, p.T_cur_ref_true) * 1000);
    deg.push_back(rotationErrorDeg(result.T_cur_ref, p.T_cur_ref_true));
    std::cout << "room " << seed << ": " << result.features_used << " features, " << mm.back() << " mm, "
              << deg.back() << " deg\n";
    EXPECT_GT(result.features_used, 150);
    EXPECT_LT(mm.back(), 8.0);
    EXPECT_LT(deg.back(), 0.15);
  }
  EXPECT_LT(median(mm), 1.5);
  EXPECT_LT(median(deg), 0.03);
}

TEST(SparseImageAlignment, PlanePatchesFollowTheScaleChangeOfAForwardStep) {
  // The same 1 m steps at three places of the drive, aligned from the same perturbed start with
  // SVO's rigid patches and with plane patches (each pixel on its feature's fronto-parallel
  // plane). Measured rigid / plane: 10.8 / 3.8, 8.4 / 1.1, 8.9 / 4.7 mm (issue 5's 1 mm is not
  // reached by either: the sampled patches' residual at the true pose, not the warp, sets the
  // optimum; see the test above).
  for (int ref_index : {10, 30, 50}) {
    SCOPED_TRACE("reference frame " + std::to_string(ref_index));
    FramePair p = renderPair(1241, 376, ref_index);
    tracking::SparseAlignmentOptions o;
    const auto rigid = alignFromPerturbedStart(p, o);
    o.plane_patches = true;
    const auto plane = alignFromPerturbedStart(p, o);
    const double rigid_error = translationError(rigid.T_cur_ref, p.T_cur_ref_true);
    const double plane_error = translationError(plane.T_cur_ref, p.T_cur_ref_true);
    std::cout << "reference frame " << ref_index << ": rigid " << rigid_error * 1000 << " mm, plane "
              << plane_error * 1000 << " mm, " << rotationErrorDeg(plane.T_cur_ref, p.T_cur_ref_true)
              << " deg, rms " << rigid.final_rms << " / " << plane.final_rms << "\n";
    // Patches inside the current image: each plane pixel is checked on its own, so a patch at
    // the border may count for one model and not the other.
    EXPECT_NEAR(plane.features_used, rigid.features_used, 3);
    EXPECT_LT(plane_error, 0.7 * rigid_error);
    EXPECT_LT(plane_error, 0.009);
    EXPECT_LT(rotationErrorDeg(plane.T_cur_ref, p.T_cur_ref_true), 0.03);
    EXPECT_LT(plane.final_rms, rigid.final_rms) << "the warped patches explain the image better";
  }
}

TEST(SparseImageAlignment, FinerLevelsGetCloserWhenTheAlignmentMayGoOnToThem) {
  // Levels 1 and 0 hold four and sixteen times the pixels of level 2, so going on to them must
  // bring the pose closer. It did not while the rollback test compared the Tukey-weighted
  // squares, which a step towards smaller residuals can raise: at frame 30 the first step on
  // level 1 and on level 0 was rolled back and the result stayed at level 2's (7.3 mm both).
  // Measured now, levels 4..2 / 4..0: 10.8 / 4.7, 8.4 / 5.2, 8.9 / 3.8 mm.
  for (int ref_index : {10, 30, 50}) {
    SCOPED_TRACE("reference frame " + std::to_string(ref_index));
    FramePair p = renderPair(1241, 376, ref_index);
    tracking::SparseAlignmentOptions o;
    const auto coarse = alignFromPerturbedStart(p, o);
    o.min_level = 0;
    const auto fine = alignFromPerturbedStart(p, o);
    const double coarse_error = translationError(coarse.T_cur_ref, p.T_cur_ref_true);
    const double fine_error = translationError(fine.T_cur_ref, p.T_cur_ref_true);
    std::cout << "reference frame " << ref_index << ": levels 4..2 " << coarse_error * 1000
              << " mm, 4..0 " << fine_error * 1000 << " mm\n";
    EXPECT_LT(fine_error, 0.7 * coarse_error);
  }
}

TEST(SparseImageAlignment, TukeyWeightsKeepOccludedPatchesFromPullingThePose) {
  // Every fifth feature's patch is covered in the current image by a bright occluder (a
  // passing car, a reflection) of its own texture: those residuals are gross. With Tukey
  // weights they stop counting; the plain least squares follows them. Measured with 35 patches
  // covered: Tukey 8.3 mm (8.4 without occluders), plain 62.6 mm.
  FramePair p = renderPair(1241, 376, 30);
  cv::Mat occluded = p.cur->image(0).clone();
  cv::RNG noise(12345);
  int covered = 0, n = 0;
  for (const auto& f : p.ref->features()) {
    if (!f.point || n++ % 5 != 0) continue;
    const Vec3 xyz = p.T_cur_ref_true * (p.ref->T_cam_world() * f.point->position_world);
    const geometry::Vec2 px = p.camera->project(xyz);
    const int half = 4 << f.level;  // the 4x4 level patch and more
    const cv::Rect box(int(px.x()) - half, int(px.y()) - half, 2 * half, 2 * half);
    const cv::Rect inside = box & cv::Rect(0, 0, occluded.cols, occluded.rows);
    if (inside.area() == 0) continue;
    cv::Mat block = occluded(inside);
    noise.fill(block, cv::RNG::UNIFORM, 160, 256);
    ++covered;
  }
  const map::Frame cur(1, 0.1, p.camera, occluded, 5);
  tracking::SparseAlignmentOptions o;
  const auto weighted = alignFromPerturbedStart(p, cur, o);
  o.robust_weights = false;
  const auto plain = alignFromPerturbedStart(p, cur, o);
  const double weighted_error = translationError(weighted.T_cur_ref, p.T_cur_ref_true);
  const double plain_error = translationError(plain.T_cur_ref, p.T_cur_ref_true);
  std::cout << covered << " patches occluded: Tukey " << weighted_error * 1000 << " mm, "
            << rotationErrorDeg(weighted.T_cur_ref, p.T_cur_ref_true) << " deg; plain "
            << plain_error * 1000 << " mm, " << rotationErrorDeg(plain.T_cur_ref, p.T_cur_ref_true) << " deg\n";
  ASSERT_GT(covered, 25);
  EXPECT_LT(weighted_error, 0.5 * plain_error);
  EXPECT_LT(weighted_error, 0.015);
}

TEST(SparseImageAlignment, CountsTheFeaturesWhosePatchStaysInTheCurrentImage) {
  // A 1 m step forward pushes the border features out of the view: the count the tracker's
  // quality and relocalisation tests use is of the patches inside the current image at the
  // result (SVO's measurements / patch area), not of the reference's patches.
  FramePair p = renderPair(1241, 376, 30);
  tracking::SparseAlignmentOptions o;
  o.max_iterations = 30;
  const auto result = tracking::SparseImageAligner(o).align(*p.ref, *p.cur, p.T_cur_ref_true);
  const int level = o.min_level;
  const auto inside = [&](const cv::Mat& img, const geometry::Vec2& px0, int border) {
    const geometry::Vec2 c = image::levelFromBase(px0, level);
    return image::canInterpolate(img, c.x() - 2 - border, c.y() - 2 - border) &&
           image::canInterpolate(img, c.x() + 1 + border, c.y() + 1 + border);
  };
  int in_reference = 0, in_current = 0;
  for (const auto& f : p.ref->features()) {
    if (!f.point || !inside(p.ref->image(level), f.px, 1)) continue;
    ++in_reference;
    const Vec3 xyz = result.T_cur_ref * (p.ref->T_cam_world() * f.point->position_world);
    in_current += xyz.z() > 0 && inside(p.cur->image(level), p.camera->project(xyz), 0);
  }
  std::cout << in_reference << " patches in the reference, " << in_current << " in the current image, counted "
            << result.features_used << "\n";
  EXPECT_LT(in_current, in_reference - 5) << "the step should push some out";
  EXPECT_NEAR(result.features_used, in_current, 2);
}

TEST(SparseImageAlignment, TheFinalErrorIsThePlainPhotometricErrorAtTheReturnedPose) {
  // Alignments of the same frames from different starts are compared by final_rms (the first
  // step after the first keyframe keeps the lowest), so it is the unweighted error at the
  // returned pose, not the Tukey loss at each alignment's own scale. The reference image 3 grey
  // levels brighter: at the start, without iterations, every residual is 3.
  FramePair p = renderPair(1241, 376, 30);
  double brightest = 0;
  cv::minMaxLoc(p.ref->image(0), nullptr, &brightest);
  ASSERT_LE(brightest, 252);
  const map::Frame brighter(2, 0.2, p.camera, p.ref->image(0) + 3, 5);
  tracking::SparseAlignmentOptions none;
  none.max_iterations = 0;
  const auto at_start = tracking::SparseImageAligner(none).align(*p.ref, brighter, SE3());
  EXPECT_EQ(at_start.iterations, 0);
  EXPECT_NEAR(at_start.final_rms, 3.0, 1e-4);
  EXPECT_GT(at_start.features_used, 100);
  // After iterating from the perturbed start: the error of a zero-iteration alignment started
  // where it ended, and the count of patches inside the image there.
  const auto aligned = alignFromPerturbedStart(p, brighter);
  const auto there = tracking::SparseImageAligner(none).align(*p.ref, brighter, aligned.T_cur_ref);
  EXPECT_GT(aligned.iterations, 0);
  EXPECT_DOUBLE_EQ(aligned.final_rms, there.final_rms);
  EXPECT_EQ(aligned.features_used, there.features_used);
}

TEST(SparseImageAlignment, WithoutPointsNothingChanges) {
  FramePair p = renderPair(320, 96, 5);
  for (auto& f : p.ref->features()) f.point.reset();
  cnnsvo::geometry::Vec6 xi;  // a start that is not the identity: it must come back unchanged
  xi << 0.1, -0.05, 0.3, 0.01, 0.02, -0.03;
  const SE3 start = SE3::exp(xi);
  const auto result = tracking::SparseImageAligner().align(*p.ref, *p.cur, start);
  EXPECT_EQ(result.features_used, 0);
  EXPECT_EQ(result.iterations, 0);
  EXPECT_LT((result.T_cur_ref * start.inverse()).log().norm(), 1e-15);
}

TEST(FeatureMatcher, MatchesFineFeaturesAtTheirProjectionAndRefusesCoarsePatchesMagnifiedFourfold) {
  // The reprojection matcher searches on the level of the scale change alone (level-0
  // precision). There the patch of a feature found on level 2 or 3 would be magnified 4x or 8x,
  // a blur the alignment cannot place: refused. Features of levels 0 and 1, started at their
  // true projection in the next frame of the drive (1 m on, exact points), stay there.
  FramePair p = renderPair(1241, 376, 30);
  map::Frame& cur = *p.cur;
  cur.setPose(p.T_cur_ref_true * p.ref->T_cam_world());
  constexpr int kLevels = 4;
  int tried[kLevels] = {}, matched[kLevels] = {}, near_truth[kLevels] = {};
  auto& features = p.ref->features();
  for (size_t i = 0; i < features.size(); ++i) {
    map::MapPoint& point = *features[i].point;
    point.observations.push_back({p.ref.get(), int(i)});
    const Vec3 xyz = cur.T_cam_world() * point.position_world;
    const geometry::Vec2 truth = p.camera->project(xyz);
    if (xyz.z() <= 0 || !p.camera->isInFrame(truth, 16)) continue;
    const int level = std::min(features[i].level, kLevels - 1);
    ++tried[level];
    const auto match = tracking::findMatchDirect(point, cur, truth);
    if (!match) continue;
    ++matched[level];
    near_truth[level] += (match->px - truth).norm() < 0.5;
  }
  for (int l = 0; l < kLevels; ++l)
    std::cout << "level " << l << ": " << tried[l] << " in view, " << matched[l] << " matched, "
              << near_truth[l] << " within 0.5 px\n";
  // Measured: level 0 85 in view, 79 matched, 74 within 0.5 px (the others sit on depth edges,
  // where the point from the pixel's depth is not the corner's); level 1 31 / 19 / 14; levels 2
  // and 3 52 in view, none matched (2 matched with the magnified patch aligned).
  ASSERT_GT(tried[0], 60);
  EXPECT_GT(near_truth[0], 0.8 * tried[0]);
  EXPECT_GE(near_truth[0], 0.9 * matched[0]);
  ASSERT_GT(tried[1], 10);
  EXPECT_GT(near_truth[1], 0.3 * tried[1]);
  ASSERT_GT(tried[2] + tried[3], 5);
  EXPECT_EQ(matched[2] + matched[3], 0);
}

TEST(FeatureMatcher, WarpsThePatchByThePointsDistanceFromItsKeyframe) {
  // A facade 8 m ahead of a keyframe that is not at the world's origin; the current camera has
  // driven 4 m towards it, so every patch is seen twice as large: the warp from the point's
  // distance to the keyframe (along its bearing) picks search level 1, where the patch has its
  // reference size again, and the match lands on the true projection. A distance from another
  // centre (the world's origin, the current camera) or 10 % off warps by another scale and the
  // alignment fails for a third or more of the patches (measured: 27 of 33 within 0.5 px; with
  // the distance 10 % short 16, 10 % long 22). The z-depth, under 8 % short in this view, passes.
  using synth::Material;
  synth::StreetScene scene;
  scene.surfaces = {wall(Vec3(-10, -4, 12), Vec3(1, 0, 0), Vec3(0, 1, 0), 24, 9, Material::Facade, 7)};
  const geometry::PinholeCamera camera = synth::kittiLikeCamera(1241, 376);
  const SE3 T_world_ref(SO3(), Vec3(2, 0.5, 4)), T_world_cur(SO3(), Vec3(2, 0.5, 8));
  const auto view = [&](const SE3& T_world_cam, int frame) {
    const synth::RenderedView v = synth::renderView(scene, camera, T_world_cam);
    return synth::DriveFrame{synth::formImage(v.radiance, camera, frame, 1, exactFormation()), v.depth};
  };
  FramePair p = pairFromViews(camera, view(T_world_ref, 0), view(T_world_cur, 1), T_world_ref, T_world_cur);
  map::Frame& cur = *p.cur;
  cur.setPose(T_world_cur.inverse());
  int tried = 0, on_level_1 = 0, near_truth = 0;
  auto& features = p.ref->features();
  for (size_t i = 0; i < features.size(); ++i) {
    if (features[i].level != 0) continue;
    map::MapPoint& point = *features[i].point;
    point.observations.push_back({p.ref.get(), int(i)});
    const geometry::Vec2 truth = p.camera->project(cur.T_cam_world() * point.position_world);
    if (!p.camera->isInFrame(truth, 16)) continue;
    ++tried;
    const auto match = tracking::findMatchDirect(point, cur, truth);
    if (!match) continue;
    on_level_1 += match->level == 1;
    near_truth += match->level == 1 && (match->px - truth).norm() < 0.5;
  }
  std::cout << tried << " level-0 features in view, " << on_level_1 << " matched on level 1, "
            << near_truth << " of them within 0.5 px\n";
  ASSERT_GT(tried, 25);
  EXPECT_GE(near_truth, 0.7 * tried);
}

TEST(Frame, RejectsAnImageOfTheWrongSizeOrType) {
  const auto camera = std::make_shared<geometry::PinholeCamera>(64, 32, 50, 50, 32, 16);
  EXPECT_THROW(map::Frame(0, 0, camera, cv::Mat(32, 60, CV_8UC1), 3), std::invalid_argument);
  EXPECT_THROW(map::Frame(0, 0, camera, cv::Mat(32, 64, CV_8UC3), 3), std::invalid_argument);
  EXPECT_NO_THROW(map::Frame(0, 0, camera, cv::Mat(32, 64, CV_8UC1, cv::Scalar(0)), 3));
}

