// Depth filter: the seed model against an independent reference (tools/reference/
// seed_reference.py), the epipolar matcher and the seeds' convergence on rendered frames with
// exact poses, the CNN prior (simulated network) against SVO's.
#include <gtest/gtest.h>

#include <algorithm>
#include <array>
#include <map>
#include <memory>
#include <cmath>
#include <limits>
#include <set>

#include "cnnsvo/depth/simulated_depth.hpp"
#include "cnnsvo/error.hpp"
#include "cnnsvo/eval/alignment.hpp"
#include "cnnsvo/mapping/vo_run.hpp"
#include "cnnsvo/image/feature_detection.hpp"
#include "cnnsvo/mapping/convergence_experiment.hpp"
#include "cnnsvo/mapping/depth_filter.hpp"
#include "cnnsvo/mapping/mapper.hpp"
#include "rendered_drive.hpp"
#include "cnnsvo/statistics.hpp"

using namespace cnnsvo;
using geometry::SE3;
using geometry::SO3;
using geometry::Vec2;
using geometry::Vec3;

namespace {

mapping::Seed seedWith(double a, double b, double mu, double sigma2, double z_range) {
  mapping::Seed s;
  s.a = a;
  s.b = b;
  s.mu = mu;
  s.sigma2 = sigma2;
  s.z_range = z_range;
  return s;
}

void expectRel(double got, double want, double tol, const char* what) {
  EXPECT_NEAR(got, want, tol * std::abs(want)) << what;
}

}  // namespace

// ---------------------------------------------------------------- seed model

TEST(Seed, UpdateMatchesTheIndependentReference) {
  struct Case {
    double a, b, mu, sigma2, z_range, x, tau2;
    double a_new, b_new, mu_new, sigma2_new, c1;  // tools/reference/seed_reference.py
  };
  const Case cases[] = {
      {10, 10, 0.1, 0.0002777777777777778, 0.5, 1 / 10.5, 1e-5, 10.758071355713906,
       9.9329391618089957, 0.095777132017453637, 3.3021328589703455e-05, 0.91872715828278528},
      {10, 10, 0.1, 0.0002777777777777778, 0.5, 1 / 3.0, 1e-5, 9.9999999999999876,
       10.999999999999988, 0.10000000000000001, 0.00027777777777777783, 9.7373547516964421e-41},
      {12.3, 8.1, 0.25, 0.004, 0.8, 0.21, 2e-4, 12.842411785310359, 8.0399592474869692,
       0.21720961933643532, 0.00089491022819405269, 0.86074749241857196},
  };
  for (const Case& c : cases) {
    mapping::Seed s = seedWith(c.a, c.b, c.mu, c.sigma2, c.z_range);
    const mapping::SeedUpdate update = mapping::updateSeed(s, c.x, c.tau2);
    ASSERT_TRUE(update.applied);
    expectRel(update.inlier_probability, c.c1, 1e-9, "inlier probability");
    expectRel(s.a, c.a_new, 1e-12, "a");
    expectRel(s.b, c.b_new, 1e-12, "b");
    expectRel(s.mu, c.mu_new, 1e-12, "mu");
    expectRel(s.sigma2, c.sigma2_new, 1e-9, "sigma2");
    EXPECT_EQ(s.updates, 1);
  }
}

TEST(Seed, AnInlierShrinksSigmaAndAnOutlierLowersTheInlierRatio) {
  mapping::Seed in = seedWith(10, 10, 0.1, 1e-4, 0.5);
  mapping::updateSeed(in, 0.101, 1e-6);
  EXPECT_LT(in.sigma2, 1e-4 / 10);
  EXPECT_GT(in.a / (in.a + in.b), 0.5);
  mapping::Seed out = seedWith(10, 10, 0.1, 1e-4, 0.5);
  mapping::updateSeed(out, 0.4, 1e-6);
  EXPECT_LT(out.a / (out.a + out.b), 0.5);
  EXPECT_NEAR(out.mu, 0.1, 1e-6) << "the outlier barely moves the mean";
  EXPECT_NEAR(out.sigma2, 1e-4, 1e-8);
  // Not finite: refused, unchanged.
  mapping::Seed bad = seedWith(10, 10, 0.1, 1e-4, 0.5);
  EXPECT_FALSE(mapping::updateSeed(bad, 0.1, std::nan("")));
  EXPECT_EQ(bad.mu, 0.1);
  // An infinite tau (a ray turned past the baseline near the focus of expansion) carries no
  // weight: refused, nothing changed, not counted.
  mapping::Seed blind = seedWith(10, 10, 0.1, 1e-4, 0.5);
  EXPECT_FALSE(mapping::updateSeed(blind, 0.12, std::numeric_limits<double>::infinity()));
  EXPECT_EQ(blind.a, 10);
  EXPECT_EQ(blind.b, 10);
  EXPECT_EQ(blind.mu, 0.1);
  EXPECT_EQ(blind.sigma2, 1e-4);
  EXPECT_EQ(blind.updates, 0);
  // A measurement as certain as a seed whose variance is all but spent: the update's variance
  // (a difference of two terms near mu^2) must stay positive or the update is refused.
  mapping::Seed spent = seedWith(10, 10, 10.0, 1e-18, 0.5);
  const bool fused = mapping::updateSeed(spent, 10.0, 1e-18).applied;
  EXPECT_GT(spent.sigma2, 0.0) << (fused ? "fused" : "refused");
  EXPECT_TRUE(std::isfinite(spent.mu));
}

TEST(Seed, AnAppliedUpdateConvergesASeedBySigmaAloneAsCnnSvo) {
  // A CNN seed at 30 m with the scene's nearest point at 5 m (z_range 1 / 2.5): its prior sigma
  // 1 / 180 is under CNN-SVO's z_range / 50 already. A match at 10 m is an outlier to it (C1
  // about 0): sigma and the mean stay, and the seed converges at its 30 m all the same (the
  // spec's test; an inlier gate cost tracking on poor depth, see convergesWith).
  const mapping::SeedPrior prior = mapping::cnnPrior(30.0, 2.5);
  mapping::Seed far = seedWith(10, 10, prior.mu, prior.sigma2, prior.z_range);
  ASSERT_TRUE(mapping::converged(far, 50)) << "passes at its prior";
  const double tau2 = 1e-6;
  mapping::Seed outlier = far;
  const mapping::SeedUpdate o = mapping::updateSeed(outlier, 1 / 10.0, tau2);
  ASSERT_TRUE(o.applied);
  EXPECT_LT(o.inlier_probability, 1e-6);
  EXPECT_NEAR(1 / outlier.mu, 30.0, 1e-6);
  EXPECT_LT(outlier.a / (outlier.a + outlier.b), 0.5) << "the outlier lowers the inlier ratio";
  EXPECT_TRUE(mapping::convergesWith(outlier, o, 50));
  // Under SVO's 200 the outlier, which left sigma at the prior's, does not converge it.
  EXPECT_FALSE(mapping::convergesWith(outlier, o, 200));
  // A match at 30.3 m agrees (C1 near 1) and converges.
  mapping::Seed inlier = far;
  const mapping::SeedUpdate i = mapping::updateSeed(inlier, 1 / 30.3, tau2);
  EXPECT_GT(i.inlier_probability, 0.5);
  EXPECT_TRUE(mapping::convergesWith(inlier, i, 50));
  // A refused update never converges a seed, whatever its sigma.
  EXPECT_FALSE(mapping::convergesWith(far, mapping::SeedUpdate{}, 50));
}

TEST(Seed, TauMatchesAGeometricConstruction) {
  const double angle = mapping::pixelErrorAngle(718.856);
  EXPECT_NEAR(angle, 2 * std::atan(1 / (2 * 718.856)), 1e-15);
  // tools/reference/seed_reference.py tau_geometric: the current ray turned by one pixel angle
  // intersected with the reference ray. T_ref_cur has the current centre at t.
  const SE3 a(SO3(), Vec3(1.0, 0.0, 0.0));
  EXPECT_NEAR(mapping::computeTau(a, Vec3(0, 0, 1), 10.0, angle), 0.14248316943363371, 1e-9);
  const Vec3 f = Vec3(0.3, 0.1, 0.948683298050514).normalized();
  const SE3 b(SO3::exp(Vec3(0.01, -0.02, 0.03)), Vec3(0.2, -0.05, 1.0));  // rotation is irrelevant
  EXPECT_NEAR(mapping::computeTau(b, f, 15.0, angle), 1.6230379348734587, 1e-8);
}

TEST(Seed, InverseDepthTauMatchesAGeometricConstructionAlsoNearTheFocusOfExpansion) {
  const double angle = mapping::pixelErrorAngle(718.856);
  // tools/reference/seed_reference.py inverse_tau_geometric: |1/z - 1/l| with l where the
  // turned ray meets the reference ray.
  const SE3 sideways(SO3(), Vec3(1.0, 0.0, 0.0));
  EXPECT_NEAR(mapping::inverseDepthTau(sideways, Vec3(0, 0, 1), 10.0, angle), 0.0014048154387185513, 1e-12);
  const Vec3 f = Vec3(0.3, 0.1, 0.948683298050514).normalized();
  const SE3 oblique(SO3::exp(Vec3(0.01, -0.02, 0.03)), Vec3(0.2, -0.05, 1.0));
  EXPECT_NEAR(mapping::inverseDepthTau(oblique, f, 15.0, angle), 0.0065091910044051543, 1e-12);
  // 2 m forwards past a point 63 m away 30 px / 29 px from the focus of expansion: the rays
  // meet at just under one pixel angle, so one pixel moves the depth to infinity and beyond,
  // an inverse-depth error of about 1/z. rpg_svo's 0.5 (1/(z - tau) - 1/(z + tau)) gives
  // 2.8e-4 / 8.2e-4 here (a depth known to 1.8 % / 5 %).
  const SE3 forwards(SO3(), Vec3(0.0, 0.0, 2.0));
  const double fx = 718.856;
  EXPECT_NEAR(mapping::inverseDepthTau(forwards, Vec3(30 / fx, 0, 1).normalized(), 63.0, angle),
              0.016161388291120848, 1e-9);
  EXPECT_NEAR(mapping::inverseDepthTau(forwards, Vec3(29 / fx, 0, 1).normalized(), 63.0, angle),
              0.016736909186349506, 1e-9);
  // Within a pixel angle of the focus of expansion the turned ray passes the baseline: no
  // depth information at all.
  EXPECT_TRUE(std::isinf(mapping::inverseDepthTau(forwards, Vec3(0.5 / fx, 0, 1).normalized(), 63.0, angle)));
}

TEST(Seed, PriorsAndTheSearchInterval) {
  const auto svo = mapping::svoPrior(12.0, 2.0);
  EXPECT_DOUBLE_EQ(svo.mu, 1 / 12.0);
  EXPECT_DOUBLE_EQ(svo.z_range, 0.5);
  EXPECT_DOUBLE_EQ(svo.sigma2, 0.25 / 36);
  const auto cnn = mapping::cnnPrior(8.0, 2.0);
  EXPECT_DOUBLE_EQ(cnn.mu, 1 / 8.0);
  EXPECT_DOUBLE_EQ(cnn.sigma2, 1 / (48.0 * 48.0));
  mapping::Seed s = seedWith(10, 10, cnn.mu, cnn.sigma2, cnn.z_range);
  // A fresh CNN seed searches [6d/7, 6d/5] around its prediction d.
  EXPECT_NEAR(s.searchMinDepth(), 6 * 8.0 / 7, 1e-12);
  EXPECT_NEAR(s.searchMaxDepth(), 6 * 8.0 / 5, 1e-12);
  // Where mu - sigma reaches 0 the far end is 1 / 1e-8 (SVO's max(mu - sigma, 1e-8)): the ray
  // to "infinity", searched as far as the camera sees.
  const mapping::Seed wide = seedWith(10, 10, 0.05, 0.06 * 0.06, 0.5);
  EXPECT_NEAR(wide.searchMinDepth(), 1 / 0.11, 1e-12);
  EXPECT_DOUBLE_EQ(wide.searchMaxDepth(), 1e8);
  // Convergence: sqrt(sigma2) < z_range / threshold.
  s.sigma2 = std::pow(0.5 / 50 * 0.99, 2);
  EXPECT_TRUE(mapping::converged(s, 50));
  EXPECT_FALSE(mapping::converged(s, 200));
  // Relative: sqrt(sigma2) < mu / threshold. This seed at 8 m (mu 0.125) has sigma/mu 7.9 %:
  // converged in the absolute test, not within 1/50 relative; at sigma 0.99 mu / 50 it is.
  EXPECT_FALSE(mapping::converged(s, 50, /*relative=*/true));
  s.sigma2 = std::pow(cnn.mu / 50 * 0.99, 2);
  EXPECT_TRUE(mapping::converged(s, 50, true));
  EXPECT_FALSE(mapping::converged(s, 60, true));

  // The filter picks the test by the seed's prior: with seed_convergence_relative "cnn" a seed
  // from the network's depth takes the relative one, a seed on SVO's prior (a keyframe pixel
  // without depth) the absolute one. s: sigma 0.99 mu / 50 = 0.00248 (7.9 % of z_range / 50).
  mapping::DepthFilterOptions f;
  EXPECT_EQ(f.relative, mapping::RelativeConvergence::None) << "CNN-SVO's test by default";
  f.relative = mapping::RelativeConvergence::CnnSeeds;
  f.convergence_threshold = 50;
  f.relative_threshold = 50;
  const mapping::SeedUpdate applied{true, 1.0};
  s.sigma2 = std::pow(0.5 / 50 * 1.5, 2);  // sigma 0.015: over both bounds (0.01 and 0.0025)
  EXPECT_FALSE(f.converges(s, applied));
  s.sigma2 = std::pow(0.5 / 50 * 0.5, 2);  // 0.005: under z_range / 50, over mu / 50
  s.from_depth_prior = false;
  EXPECT_TRUE(f.converges(s, applied));
  EXPECT_FALSE(f.relativeTest(s));
  s.from_depth_prior = true;
  EXPECT_TRUE(f.relativeTest(s));
  EXPECT_FALSE(f.converges(s, applied));
  f.relative_threshold = 20;  // mu / 20 = 0.00625 > 0.005
  EXPECT_TRUE(f.converges(s, applied));
  EXPECT_FALSE(f.converges(s, mapping::SeedUpdate{})) << "only after an applied update";
  f.relative = mapping::RelativeConvergence::None;
  f.relative_threshold = 50;
  EXPECT_TRUE(f.converges(s, applied)) << "CNN-SVO's test";
  f.relative = mapping::RelativeConvergence::All;
  s.from_depth_prior = false;
  EXPECT_FALSE(f.converges(s, applied));
  EXPECT_EQ(mapping::parseRelativeConvergence("cnn"), mapping::RelativeConvergence::CnnSeeds);
  EXPECT_THROW(mapping::parseRelativeConvergence("true"), InputError);
}

// ---------------------------------------------------------------- matcher pieces

TEST(EpipolarMatcher, ZmssdIgnoresABrightnessOffsetAndTriangulationIsExact) {
  unsigned char a[64], b[64], c[64];
  for (int i = 0; i < 64; ++i) {
    a[i] = static_cast<unsigned char>(50 + (i * 37) % 100);
    b[i] = static_cast<unsigned char>(a[i] + 20);
    c[i] = a[63 - i];
  }
  EXPECT_EQ(mapping::zmssd8x8(a, 8, a, 8), 0);
  EXPECT_EQ(mapping::zmssd8x8(a, 8, b, 8), 0);
  int direct = 0, sa = 0, sc = 0;
  for (int i = 0; i < 64; ++i) {
    direct += (a[i] - c[i]) * (a[i] - c[i]);
    sa += a[i];
    sc += c[i];
  }
  EXPECT_EQ(mapping::zmssd8x8(a, 8, c, 8), direct - (sa - sc) * (sa - sc) / 64);

  const SE3 T_cur_ref(SO3::exp(Vec3(0.01, 0.05, -0.02)), Vec3(-1.0, 0.1, -0.3));
  const Vec3 f_ref = Vec3(0.2, -0.1, 1).normalized();
  const Vec3 p_cur = T_cur_ref * (f_ref * 13.5);
  const auto d = mapping::depthFromTriangulation(T_cur_ref, f_ref, p_cur.normalized());
  ASSERT_TRUE(d.has_value());
  EXPECT_NEAR(*d, 13.5, 1e-9);
  EXPECT_FALSE(mapping::depthFromTriangulation(SE3(), f_ref, f_ref).has_value()) << "no baseline";
  // Rays closer than 1 mrad (det = sin^2 of their angle below 1e-6) are too near parallel: a
  // point 10 m ahead seen after sideways steps of 5 mm (0.5 mrad) and of 2 cm (2 mrad).
  const Vec3 ahead = Vec3(0, 0, 1);
  for (const auto& [step_m, solvable] : {std::pair{0.005, false}, {0.02, true}}) {
    const SE3 T(SO3(), Vec3(-step_m, 0, 0));
    const auto z = mapping::depthFromTriangulation(T, ahead, (T * (ahead * 10.0)).normalized());
    EXPECT_EQ(z.has_value(), solvable) << step_m;
    if (z) {
      EXPECT_NEAR(*z, 10.0, 1e-6);
    }
  }
}

// ---------------------------------------------------------------- repetitive texture

namespace {
// A brick wall: identical bricks 0.3 m x 0.1 m (rows offset by half a brick) with dark mortar,
// plus a faint non-periodic texture, seen from a camera at x along the world's x axis. 4x4
// samples per pixel (both views are the same band-limited picture of the wall).
// The wall is the plane z = wall_z + slope * x of the world (the reference camera's frame).
double wallDistance(const Vec3& origin, const Vec3& ray, double wall_z, double slope) {
  return (wall_z + slope * origin.x() - origin.z()) / (ray.z() - slope * ray.x());
}
cv::Mat brickWall(const geometry::PinholeCamera& cam, double wall_z, double slope, double x) {
  const auto brightness = [](double X, double Y) {
    const double row = std::floor(Y / 0.1);
    const double u = std::fmod(X + (std::fmod(row, 2.0) != 0 ? 0.15 : 0.0) + 1000.0, 0.3);
    const double v = std::fmod(Y + 1000.0, 0.1);
    const bool mortar = u < 0.02 || v < 0.015;
    // Faint texture that does not repeat with the bricks (incommensurate frequencies).
    const double faint = 4.0 * (std::sin(41.3 * X + 7.1 * Y) + std::sin(17.9 * X - 29.7 * Y + 1.3));
    return (mortar ? 60.0 : 170.0) + faint;
  };
  cv::Mat img(cam.height(), cam.width(), CV_8UC1);
  for (int v = 0; v < img.rows; ++v)
    for (int u = 0; u < img.cols; ++u) {
      double sum = 0;
      for (int j = 0; j < 4; ++j)
        for (int i = 0; i < 4; ++i) {
          const Vec3 ray = cam.unproject(Vec2(u - 0.375 + 0.25 * i, v - 0.375 + 0.25 * j));
          const Vec3 origin(x, 0, 0);
          const Vec3 p = origin + ray * wallDistance(origin, ray, wall_z, slope);
          sum += brightness(p.x(), p.y());
        }
      img.at<uchar>(v, u) = uchar(std::clamp(std::lround(sum / 16), 0L, 255L));
    }
  return img;
}
}  // namespace

TEST(EpipolarMatcher, OnRepetitiveTextureTheWideSvoPriorMatchesWrongBricksAndTheCnnPriorDoesNot) {
  // A wall 10 m ahead, receding to the right (z = 10 + 0.3 x, so the disparity and its sub-pixel
  // phase vary over the image), the camera moved 0.5 m sideways: matches lie 31-41 px to the
  // left and the bricks repeat about every 19-24 px along the epipolar line. SVO's prior (scene median
  // 10 m, nearest 4 m) searches 5.5-60 m, about three bricks; the CNN prior (within 8 % of the
  // truth) searches less than one. Measured: CNN prior 116 of 116 true, 0 wrong, 12.8 positions
  // per search; SVO prior 96 true, 20 wrong (another brick whose sub-pixel phase suits the
  // integer scan better), 62.8 positions. The wrong share depends on the geometry: 44 / 18 / 2
  // of about 113 seeds for slopes 0.1 / 0.3 / 0.5 (without the faint texture), never for the
  // CNN prior.
  const auto cam = std::make_shared<geometry::PinholeCamera>(synth::kittiLikeCamera(640, 192));
  const double wall_z = 10.0, slope = 0.3, baseline = 0.5;
  auto ref = std::make_shared<map::Frame>(0, 0.0, cam, brickWall(*cam, wall_z, slope, 0.0), 5);
  auto cur = std::make_shared<map::Frame>(1, 0.1, cam, brickWall(*cam, wall_z, slope, baseline), 5);
  cur->setPose(SE3(SO3(), Vec3(-baseline, 0, 0)));  // T_cam_world: the camera sits at x = +0.5
  image::DetectorOptions d;
  const image::FeatureGrid grid(cam->width(), cam->height(), d.cell_size);
  int tried = 0, cnn_true = 0, cnn_wrong = 0, svo_true = 0, svo_wrong = 0;
  double cnn_steps = 0, svo_steps = 0;
  for (const auto& c : image::detectFeatures(ref->pyramid(), d, grid)) {
    const Vec3 f = cam->unproject(c.px);
    const double truth = wallDistance(Vec3::Zero(), f, wall_z, slope);
    const Vec2 px_true = cam->project(cur->T_cam_world() * (f * truth));
    if (!cam->isInFrame(px_true, 12)) continue;
    ++tried;
    const double d_cnn = truth * (1.0 + 0.08 * std::sin(1.7 * tried));  // a network within 8 %
    const auto search = [&](const mapping::SeedPrior& p, int& good, int& bad, double& steps) {
      mapping::Seed s;
      s.mu = p.mu;
      s.sigma2 = p.sigma2;
      const auto m = mapping::findEpipolarMatchDirect(*ref, *cur, c.px, f, c.level, 1 / p.mu,
                                                      s.searchMinDepth(), s.searchMaxDepth()).match;
      if (!m) return;
      steps += m->steps;
      ((m->px_cur - px_true).norm() < std::max(1.0, double(1 << m->search_level)) ? good : bad)++;
    };
    search(mapping::cnnPrior(d_cnn, 2.0), cnn_true, cnn_wrong, cnn_steps);
    search(mapping::svoPrior(wall_z, 2.0), svo_true, svo_wrong, svo_steps);
  }
  std::cout << tried << " seeds on the wall: CNN prior " << cnn_true << " true, " << cnn_wrong
            << " wrong, " << cnn_steps / std::max(1, cnn_true + cnn_wrong) << " steps; SVO prior "
            << svo_true << " true, " << svo_wrong << " wrong, "
            << svo_steps / std::max(1, svo_true + svo_wrong) << " steps\n";
  ASSERT_GT(tried, 40);
  EXPECT_GE(cnn_true, 0.8 * tried);
  EXPECT_LE(cnn_wrong, 0.05 * tried);
  EXPECT_GT(svo_wrong, 3 * std::max(cnn_wrong, 1)) << "the long search lands on other bricks";
  EXPECT_GT(svo_steps / std::max(1, svo_true + svo_wrong), 3 * cnn_steps / std::max(1, cnn_true + cnn_wrong));
}

// ---------------------------------------------------------------- on rendered frames

namespace {

// A drive at 10 m/s with exact poses; the reference keyframe is frame `ref`.
struct Scene : test::RenderedDrive {
  std::shared_ptr<geometry::PinholeCamera> camera;
  std::shared_ptr<map::Frame> frame(int i) const {
    auto f = std::make_shared<map::Frame>(i, i, camera, frames[size_t(i)].image, 5);
    f->setPose(options.poses[size_t(i)].inverse());
    return f;
  }
};

Scene renderScene(int count) {
  Scene s{test::renderDrive(count), nullptr};
  s.camera = std::make_shared<geometry::PinholeCamera>(s.options.camera);
  return s;
}

// True depth along the bearing at a pixel whose 7x7 neighbourhood is depth-smooth (a seed on a
// depth edge has no single true depth); empty otherwise.
std::optional<double> smoothTrueDepth(const cv::Mat& depth, const map::Frame& f, const Vec2& px) {
  const int u = int(std::lround(px.x())), v = int(std::lround(px.y()));
  if (u < 3 || v < 3 || u >= depth.cols - 3 || v >= depth.rows - 3) return std::nullopt;
  double lo = 1e30, hi = 0;
  for (int dy = -3; dy <= 3; ++dy)
    for (int dx = -3; dx <= 3; ++dx) {
      const double z = depth.at<float>(v + dy, u + dx);
      lo = std::min(lo, z);
      hi = std::max(hi, z);
    }
  if (!std::isfinite(hi) || hi > 1.02 * lo) return std::nullopt;
  return double(depth.at<float>(int(px.y()), int(px.x()))) / f.camera().unproject(px).z();
}

struct FilterRun {
  std::vector<double> updates_to_converge;  // per converged, depth-smooth seed
  std::vector<double> converged_rel_error;
  std::vector<double> prior_rel_error;      // the CNN prior's error at the same seeds
  int seeds = 0, smooth_seeds = 0, converged_smooth = 0;
};

FilterRun runFilter(const Scene& scene, mapping::PriorKind prior, int ref, int updates,
                    double convergence_threshold = 50) {
  mapping::DepthFilterOptions o;
  o.prior = prior;
  o.convergence_threshold = convergence_threshold;
  mapping::DepthFilter filter(o);
  map::Map map;
  const auto kf = scene.frame(ref);
  map.addKeyframe(kf);  // converged seeds anchor their points in a keyframe of the map
  const cv::Mat& gt = scene.frames[size_t(ref)].depth;
  depth::SimulatedDepthPredictor simulated;
  const cv::Mat cnn = simulated.degrade(gt, ref);
  // Scene depth from the ground truth at finite pixels, as the tracker would from its points.
  std::vector<double> z;
  for (int v = 0; v < gt.rows; v += 4)
    for (int u = 0; u < gt.cols; u += 4)
      if (std::isfinite(gt.at<float>(v, u))) z.push_back(gt.at<float>(v, u));
  const double zmin = *std::min_element(z.begin(), z.end());
  FilterRun run;
  run.seeds = filter.addKeyframe(kf, median(z), 0.5 * zmin, cnn);
  std::vector<mapping::ConvergedSeed> converged;
  for (int i = 1; i <= updates; ++i) {
    const auto stats = filter.updateSeeds(*scene.frame(ref + i), map);
    converged.insert(converged.end(), stats.promoted.begin(), stats.promoted.end());
  }
  std::set<int> smooth_ids;
  // Seeds in depth-smooth places, counted from the initial seeds (converged ones included).
  for (const auto& c : converged) {
    // SVO: a converged seed becomes a candidate point at its depth, observed in its keyframe
    // only, listed among the map's candidates until a keyframe observes it.
    EXPECT_EQ(c.point->type, map::PointType::Candidate);
    EXPECT_EQ(c.point->observations.size(), 1u);
    if (c.point->observations.size() == 1) {
      EXPECT_EQ(c.point->observations[0].keyframe, kf.get());
      EXPECT_EQ(kf->features()[size_t(c.point->observations[0].feature)].point, c.point);
    }
    EXPECT_LT((c.point->position_world - kf->T_world_cam() * (c.seed.bearing / c.seed.mu)).norm(), 1e-9);
    EXPECT_EQ(std::count(map.candidates().begin(), map.candidates().end(), c.point), 1);
    const auto truth = smoothTrueDepth(gt, *kf, c.seed.px);
    if (!truth) continue;
    ++run.converged_smooth;
    run.updates_to_converge.push_back(c.seed.updates);
    run.converged_rel_error.push_back(std::abs(1.0 / c.seed.mu - *truth) / *truth);
    const double d_cnn = cnn.at<float>(int(c.seed.px.y()), int(c.seed.px.x())) / c.seed.bearing.z();
    run.prior_rel_error.push_back(std::abs(d_cnn - *truth) / *truth);
  }
  for (const auto& s : filter.seeds())
    if (smoothTrueDepth(gt, *kf, s.px)) ++run.smooth_seeds;
  run.smooth_seeds += run.converged_smooth;
  return run;
}

}  // namespace

class RenderedSeeds : public ::testing::Test {
 protected:
  static void SetUpTestSuite() { scene_ = new Scene(renderScene(27)); }
  static void TearDownTestSuite() { delete scene_; }
  static Scene* scene_;
};
Scene* RenderedSeeds::scene_ = nullptr;

namespace {
// Whether the 8x8 patch and its one-pixel border around `px` (level-0 pixel) lie inside the
// image on pyramid level `level`: where they do not, no patch matcher can score the match.
bool patchInside(const map::Frame& frame, const Vec2& px, int level) {
  const Vec2 q = image::levelFromBase(px, level);
  const cv::Mat& img = frame.image(level);
  const double margin = tracking::kAlignPatchHalf + 1;
  return q.x() >= margin && q.y() >= margin && q.x() < img.cols - 1 - margin && q.y() < img.rows - 1 - margin;
}

struct MatcherTally {
  int tried = 0, found_true = 0, found_wrong = 0;
  double steps = 0;
  void add(const std::optional<mapping::EpipolarMatch>& m, const Vec2& px_true) {
    if (!m) return;
    steps += m->steps;
    ((m->px_cur - px_true).norm() < double(1 << m->search_level) ? found_true : found_wrong)++;
  }
  double stepsPerSearch() const { return steps / std::max(1, found_true + found_wrong); }
};
}  // namespace

TEST_F(RenderedSeeds, CnnPriorFindsTheTrueMatchAndAShorterSearchThanSvo) {
  // Seven frame pairs (reference keyframes 0, 4, ..., 24, each with the next frame, 1 m ahead),
  // every FAST feature with a single true depth whose true match and its patch lie inside the
  // current image on the feature's level ("textured seeds": every feature is a FAST corner
  // that passed the Shi-Tomasi threshold). A match is true within one pixel of its search level.
  image::DetectorOptions d;
  const image::FeatureGrid grid(scene_->camera->width(), scene_->camera->height(), d.cell_size);
  MatcherTally cnn, svo;
  int in_frame = 0, cnn_true_in_frame = 0, coarse_matches = 0;
  const double zmin = 2.0;  // half of the nearest road point, about
  for (int ref = 0; ref <= 24; ref += 4) {
    const auto kf = scene_->frame(ref), cur = scene_->frame(ref + 1);
    const cv::Mat& gt = scene_->frames[size_t(ref)].depth;
    const cv::Mat prior = depth::SimulatedDepthPredictor().degrade(gt, ref);
    MatcherTally pair_cnn;
    for (const auto& c : image::detectFeatures(kf->pyramid(), d, grid)) {
      const auto truth = smoothTrueDepth(gt, *kf, c.px);
      if (!truth) continue;
      const Vec3 f = kf->camera().unproject(c.px);
      // Where the truth projects in the current frame.
      const Vec2 px_true = cur->camera().project(cur->T_cam_world() * (kf->T_world_cam() * (f * *truth)));
      if (!cur->camera().isInFrame(px_true, 10)) continue;
      const auto search = [&](const mapping::SeedPrior& p) {
        mapping::Seed s;
        s.mu = p.mu;
        s.sigma2 = p.sigma2;
        const auto m = mapping::findEpipolarMatchDirect(*kf, *cur, c.px, f, c.level, 1 / p.mu,
                                                        s.searchMinDepth(), s.searchMaxDepth()).match;
        if (m) {
          // The segment in search-level pixels: the level-0 segment between the interval's
          // ends, over 2^level; scanned in steps of 0.7 of them.
          // Where an end lies off the image the segment is clipped to it.
          const SE3 T_cur_kf = cur->T_cam_world() * kf->T_world_cam();
          const Vec2 near_end = cur->camera().project(T_cur_kf * (f * s.searchMinDepth()));
          const Vec2 far_end = cur->camera().project(T_cur_kf * (f * s.searchMaxDepth()));
          const double level0 = (near_end - far_end).norm();
          if (cur->camera().isInFrame(near_end) && cur->camera().isInFrame(far_end))
            EXPECT_NEAR(m->epi_length_px, level0 / double(1 << m->search_level), 1e-6);
          else
            EXPECT_LT(m->epi_length_px, level0 / double(1 << m->search_level));
          EXPECT_LE(m->steps, int(m->epi_length_px / 0.7) + 1);
          coarse_matches += m->search_level > 0;
        }
        return m;
      };
      const double d_cnn = prior.at<float>(int(c.px.y()), int(c.px.x())) / f.z();
      const auto m_cnn = search(mapping::cnnPrior(d_cnn, zmin));
      ++in_frame;
      cnn_true_in_frame += m_cnn && (m_cnn->px_cur - px_true).norm() < double(1 << m_cnn->search_level);
      if (!patchInside(*kf, c.px, c.level) || !patchInside(*cur, px_true, c.level)) continue;
      ++cnn.tried;
      ++pair_cnn.tried;
      cnn.add(m_cnn, px_true);
      pair_cnn.add(m_cnn, px_true);
      svo.add(search(mapping::svoPrior(12.0, zmin)), px_true);
    }
    std::cout << "pair " << ref << " -> " << ref + 1 << ": " << pair_cnn.tried << " seeds, CNN prior "
              << pair_cnn.found_true << " true, " << pair_cnn.found_wrong << " wrong\n";
  }
  svo.tried = cnn.tried;
  std::cout << cnn.tried << " seeds: CNN prior " << cnn.found_true << " true, " << cnn.found_wrong
            << " wrong, " << cnn.stepsPerSearch() << " steps; SVO prior " << svo.found_true << " true, "
            << svo.found_wrong << " wrong, " << svo.stepsPerSearch() << " steps; counting the "
            << in_frame - cnn.tried << " whose patch leaves an image: CNN prior " << cnn_true_in_frame
            << " of " << in_frame << " true\n";
  ASSERT_GT(cnn.tried, 400);
  // Measured 556 of 580 (95.9 %; 553 before the segment was clipped to the image and scanned
  // end to end, 548 with rpg_svo's undamped align2D), 16 wrong; the SVO prior 558 and 18. Of
  // the misses about a quarter have the truth outside the prior's +-1 sigma interval, most
  // wrong matches lie on level-2/3 patches (40-80 px of the image) across a depth edge
  // (docs/BENCHMARKS.md, seventh session). All 601 in-frame seeds: 560 true.
  EXPECT_GE(cnn.found_true, 0.95 * cnn.tried);
  EXPECT_LE(cnn.found_wrong, 0.05 * cnn.tried);
  // Measured 4.7 against 45 positions scored per search.
  EXPECT_GT(svo.stepsPerSearch(), 3 * cnn.stepsPerSearch()) << "the SVO prior searches a longer segment";
  std::cout << coarse_matches << " matches on a coarser search level\n";
  EXPECT_GT(coarse_matches, 20) << "the segment's level scaling was checked on coarse levels too";
}

TEST_F(RenderedSeeds, CnnSeedsConvergeInFewUpdatesToTheTrueDepthAndSvoSeedsTakeLonger) {
  const FilterRun cnn = runFilter(*scene_, mapping::PriorKind::Cnn, 20, 5);
  const FilterRun svo = runFilter(*scene_, mapping::PriorKind::Svo, 20, 5);
  std::cout << "CNN prior: " << cnn.converged_smooth << " of " << cnn.smooth_seeds
            << " depth-smooth seeds converged, median " << median(cnn.updates_to_converge)
            << " updates, median error " << 100 * median(cnn.converged_rel_error) << " %\n"
            << "SVO prior: " << svo.converged_smooth << " of " << svo.smooth_seeds
            << " converged, median " << median(svo.updates_to_converge) << " updates\n";
  ASSERT_GT(cnn.converged_smooth, 30);
  EXPECT_LE(median(cnn.updates_to_converge), 3);
  EXPECT_GT(median(svo.updates_to_converge), median(cnn.updates_to_converge));
  EXPECT_LT(svo.converged_smooth, cnn.converged_smooth);
  // Fusion beats the prior it started from. (The issue asks for 2 % at 95 % of the seeds; with
  // CNN-SVO's test sqrt(sigma2) < z_range / 50 a seed farther than about 4 times the nearest
  // scene depth converges at its first match, so it keeps part of the simulated network's 8 %
  // scale error: measured median 2.3 %, docs/BENCHMARKS.md.)
  EXPECT_LT(median(cnn.converged_rel_error), 0.5 * median(cnn.prior_rel_error));
  int within = 0;
  for (double e : cnn.converged_rel_error) within += e < 0.02;
  std::cout << "CNN prior error median " << 100 * median(cnn.prior_rel_error) << " %, fused "
            << 100 * median(cnn.converged_rel_error) << " %, " << within << " of "
            << cnn.converged_rel_error.size() << " within 2 %\n";

  // SVO's stricter test (z_range / 200) keeps the seeds open for a second match: fewer converge
  // within the 5 frames, still in few updates, and far more of them within 2 % (measured 47 of
  // 62 against 39 of 83, docs/BENCHMARKS.md).
  const FilterRun strict = runFilter(*scene_, mapping::PriorKind::Cnn, 20, 5, 200);
  int strict_within = 0;
  for (double e : strict.converged_rel_error) strict_within += e < 0.02;
  std::cout << "CNN prior, threshold 200: " << strict.converged_smooth << " converged, median "
            << median(strict.updates_to_converge) << " updates, median error "
            << 100 * median(strict.converged_rel_error) << " %, " << strict_within << " within 2 %\n";
  ASSERT_GT(strict.converged_smooth, 30);
  EXPECT_LE(median(strict.updates_to_converge), 3);
  EXPECT_LT(strict.converged_smooth, cnn.converged_smooth);
  EXPECT_GT(double(strict_within) / strict.converged_smooth,
            double(within) / cnn.converged_smooth + 0.2);
  EXPECT_LT(median(strict.converged_rel_error), 0.5 * median(cnn.converged_rel_error));
}

TEST_F(RenderedSeeds, OlderSeedsMatchedInANewKeyframeBlockItsNewSeedsCells) {
  // SVO marks the cell of every pixel where an older seed matched in a new keyframe, so the
  // keyframe's own seeds do not start again on the features already being followed. The same
  // frame once as a keyframe of the map and once as a plain frame: as a keyframe it gets fewer
  // new seeds, all of them in cells the plain frame also seeded, and no more fewer than matches.
  const auto kf = scene_->frame(20);
  const cv::Mat& gt = scene_->frames[20].depth;
  const cv::Mat cnn = depth::SimulatedDepthPredictor().degrade(gt, 20);
  std::vector<std::vector<Vec2>> new_seeds;
  int matched = 0;
  mapping::DepthFilterOptions o;
  o.max_new_seeds = 100000;  // every free cell's corner, so that the two sets compare cell by cell
  for (const bool as_keyframe : {true, false}) {
    mapping::DepthFilter filter(o);
    map::Map map;
    map.addKeyframe(kf);
    filter.addKeyframe(kf, 15.0, 2.0, cnn);
    const auto next = scene_->frame(21);
    if (as_keyframe) map.addKeyframe(next);
    const auto stats = filter.updateSeeds(*next, map);
    if (as_keyframe) matched = stats.updated;
    filter.addKeyframe(next, 15.0, 2.0, depth::SimulatedDepthPredictor().degrade(scene_->frames[21].depth, 21));
    std::vector<Vec2> px;
    for (const auto& seed : filter.seeds())
      if (seed.keyframe_id == next->id()) px.push_back(seed.px);
    new_seeds.push_back(px);
  }
  const auto& keyframe_seeds = new_seeds[0];
  const auto& frame_seeds = new_seeds[1];
  std::cout << matched << " older seeds matched; new seeds " << keyframe_seeds.size() << " as a keyframe, "
            << frame_seeds.size() << " as a plain frame\n";
  ASSERT_GT(matched, 50);
  EXPECT_LT(keyframe_seeds.size(), frame_seeds.size());
  EXPECT_LE(frame_seeds.size() - keyframe_seeds.size(), size_t(matched));
  for (const Vec2& p : keyframe_seeds)
    EXPECT_NE(std::find(frame_seeds.begin(), frame_seeds.end(), p), frame_seeds.end()) << p.x() << ", " << p.y();
}

TEST_F(RenderedSeeds, TheFilterHoldsNoPointOnceTheMapHasDroppedItsKeyframe) {
  // The filter once kept every seed it had promoted, with its point, for good: on a long drive
  // 19 KB per frame, and points alive long after the map had dropped their keyframes. What it
  // promotes now is held by the map (and the caller of updateSeeds) alone.
  auto kf = scene_->frame(20);
  mapping::DepthFilter filter;
  std::vector<std::weak_ptr<map::MapPoint>> promoted;
  {
    map::Map map;
    map.addKeyframe(kf);
    filter.addKeyframe(kf, 15.0, 2.0, depth::SimulatedDepthPredictor().degrade(scene_->frames[20].depth, 20));
    for (int i = 21; i <= 23; ++i)
      for (const auto& c : filter.updateSeeds(*scene_->frame(i), map).promoted) promoted.push_back(c.point);
  }
  ASSERT_GT(promoted.size(), 20u);
  // A map without the keyframe: its remaining seeds die at the next frame, and the filter lets
  // the keyframe go.
  map::Map later;
  const auto stats = filter.updateSeeds(*scene_->frame(24), later);
  EXPECT_GT(stats.dropped, 0);
  EXPECT_TRUE(filter.seeds().empty());
  kf.reset();
  for (const auto& p : promoted) EXPECT_TRUE(p.expired());
}

TEST_F(RenderedSeeds, SeedsWithoutAValidDepthPriorPixelTakeTheSvoPriorAndAreCounted) {
  // Issue 6: a seed without a valid prior pixel falls back to the SVO prior. A depth map with
  // the left half missing (NaN above, 0 below) and the right half the true depth: the left
  // seeds start at the SVO prior's mean (1 / the median scene depth), the right ones at
  // 1 / (their depth along the bearing), and the filter counts the left ones (cnnsvo warns when
  // they are most of a run's seeds).
  const auto kf = scene_->frame(20);
  cv::Mat depth = scene_->frames[20].depth.clone();
  depth(cv::Rect(0, 0, depth.cols / 2, depth.rows / 2)).setTo(std::numeric_limits<float>::quiet_NaN());
  depth(cv::Rect(0, depth.rows / 2, depth.cols / 2, depth.rows - depth.rows / 2)).setTo(0.0f);
  mapping::DepthFilter filter{mapping::DepthFilterOptions{}};
  const int added = filter.addKeyframe(kf, 15.0, 2.0, depth);
  int left = 0, left_zero = 0, right_cnn = 0;
  for (const auto& s : filter.seeds()) {
    if (s.px.x() < depth.cols / 2) {
      ++left;
      left_zero += s.px.y() >= depth.rows / 2 + 1;
      EXPECT_DOUBLE_EQ(s.mu, 1.0 / 15.0);
    } else {
      // The nearest pixel (centres at integers); corners of coarser levels lie between pixels.
      const float z = depth.at<float>(int(std::lround(s.px.y())), int(std::lround(s.px.x())));
      if (!std::isfinite(z)) continue;
      ++right_cnn;
      EXPECT_NEAR(s.mu, s.bearing.z() / z, 1e-9);
    }
  }
  ASSERT_GT(left, 10);
  ASSERT_GT(left_zero, 5) << "seeds on the zero depths";
  ASSERT_GT(right_cnn, 10);
  EXPECT_GE(filter.seedsWithoutDepthPrior(), left);
  EXPECT_LE(filter.seedsWithoutDepthPrior(), added - right_cnn);
  // Every seed of a keyframe with a depth map is counted once, with or without its prior.
  EXPECT_EQ(filter.seedsWithDepthPrior() + filter.seedsWithoutDepthPrior(), added);
  EXPECT_GE(filter.seedsWithDepthPrior(), right_cnn);
  // A keyframe without a depth map (the worker skipped it) takes the SVO prior for all its
  // seeds, counted in neither: log.json's seeds_created minus the two.
  const int with = filter.seedsWithDepthPrior(), without = filter.seedsWithoutDepthPrior();
  ASSERT_GT(filter.addKeyframe(scene_->frame(24), 15.0, 2.0, cv::Mat()), 10);
  EXPECT_EQ(filter.seedsWithDepthPrior(), with);
  EXPECT_EQ(filter.seedsWithoutDepthPrior(), without);
}

// ---------------------------------------------------------------- convergence experiment

namespace {
mapping::ConvergenceFrame convergenceFrame(const Scene& scene, int i) {
  mapping::ConvergenceFrame f;
  f.image = scene.frames[size_t(i)].image;
  f.depth_gt = scene.frames[size_t(i)].depth;
  f.depth_prior = depth::SimulatedDepthPredictor().degrade(f.depth_gt, i);
  f.T_world_cam = scene.options.poses[size_t(i)];
  return f;
}
}  // namespace

TEST_F(RenderedSeeds, ConvergenceExperimentCnnPriorConvergesSoonerAndBothCurvesFall) {
  mapping::ConvergenceOptions o;
  o.reference_every = 10;
  o.updates = 5;  // reference keyframes 0, 10 and 20 of the 27 frames
  const auto r = mapping::runConvergenceExperiment(
      *scene_->camera, int(scene_->frames.size()), [&](int i) { return convergenceFrame(*scene_, i); }, o);
  std::cout << "CNN prior: " << r.cnn.converged << " of " << r.cnn.seeds << ", median "
            << r.cnn.median_updates << " updates, wrong " << 100 * r.cnn.wrong_fraction
            << " %; SVO prior: " << r.svo.converged << " of " << r.svo.seeds << ", median "
            << r.svo.median_updates << " updates, wrong " << 100 * r.svo.wrong_fraction << " %\n"
            << "within 2 %: CNN " << 100 * r.cnn.accurate_fraction << " %, SVO " << 100 * r.svo.accurate_fraction
            << " %\n";
  EXPECT_EQ(r.reference_keyframes, 3);
  ASSERT_GT(r.cnn.converged, 50);
  // The paper's claim: the CNN prior converges in fewer updates (here <= 3 median).
  EXPECT_LE(r.cnn.median_updates, 3);
  EXPECT_GT(r.svo.median_updates, r.cnn.median_updates);
  for (const auto* p : {&r.cnn, &r.svo}) {
    int sum = 0;
    for (int n : p->updates_histogram) sum += n;
    EXPECT_EQ(sum, p->converged);
    EXPECT_LE(p->converged, p->seeds);
    ASSERT_EQ(p->curve.size(), 6u);
    EXPECT_EQ(p->curve[0].seeds, p->seeds) << "every seed has its prior";
    for (size_t k = 1; k < p->curve.size(); ++k) EXPECT_LE(p->curve[k].seeds, p->curve[k - 1].seeds);
    // Fusing measurements shrinks the error and the deviation.
    EXPECT_LT(p->curve[5].mean_abs_error, 0.5 * p->curve[0].mean_abs_error);
    EXPECT_LT(p->curve[5].mean_sigma, 0.5 * p->curve[0].mean_sigma);
    // The share within 2 % agrees with the median error on which side of 2 % half the seeds are.
    if (p->accurate_fraction > 0.5) {
      EXPECT_LE(p->median_converged_error, o.accurate_error);
    } else if (p->accurate_fraction < 0.5) {
      EXPECT_GT(p->median_converged_error, o.accurate_error);
    }
    EXPECT_LE(p->accurate_fraction + p->wrong_fraction, 1.0 + 1e-12);
  }
  // The converged seeds by true depth partition them, and their wrong counts add up.
  for (const auto* p : {&r.cnn, &r.svo}) {
    ASSERT_EQ(p->by_depth.size(), o.depth_bin_edges_m.size() + 1);
    int converged = 0;
    double wrong = 0;
    for (const auto& b : p->by_depth) {
      EXPECT_LT(b.min_m, b.max_m);
      converged += b.converged;
      wrong += b.wrong_fraction * b.converged;
    }
    EXPECT_EQ(converged, p->converged);
    EXPECT_NEAR(wrong, p->wrong_fraction * p->converged, 1e-6);
    EXPECT_TRUE(std::isinf(p->by_depth.back().max_m));
  }
  // The test sqrt(sigma2) < z_range / 50 is one bound in inverse depth for all seeds, so the CNN
  // seeds converged beyond 30 m carry a larger relative sigma than those within 20 m.
  const auto sigmaOver = [&](double lo, double hi) {
    std::vector<double> s;
    for (const auto& b : r.cnn.by_depth)
      if (b.min_m >= lo && b.max_m <= hi && b.converged > 0) s.push_back(b.median_sigma);
    return s;
  };
  for (const auto& b : r.cnn.by_depth)
    std::cout << "CNN seeds converged at " << b.min_m << "-" << b.max_m << " m: " << b.converged
              << ", median sigma/mu " << 100 * b.median_sigma << " %, wrong " << 100 * b.wrong_fraction << " %\n";
  const auto near = sigmaOver(0, 20), far = sigmaOver(30, std::numeric_limits<double>::infinity());
  ASSERT_FALSE(near.empty());
  ASSERT_FALSE(far.empty());
  EXPECT_GT(*std::min_element(far.begin(), far.end()), *std::max_element(near.begin(), near.end()));
  // Known answer: the CNN prior's deviation is 1/(6 d) on the inverse depth 1/d, i.e. 1/6 of mu.
  EXPECT_NEAR(r.cnn.curve[0].mean_sigma, 1.0 / 6.0, 1e-9);
  EXPECT_LT(r.cnn.curve[0].mean_abs_error, r.svo.curve[0].mean_abs_error);
  EXPECT_LT(r.cnn.curve[1].mean_abs_error, r.svo.curve[1].mean_abs_error);
}

TEST_F(RenderedSeeds, TheExperimentsSvoPriorTakesHalfTheNearestSceneDepth) {
  // SVO passes half the keyframe's minimum scene depth as d_min: with every true depth 10 m,
  // z_range = 1 / 5 m and the SVO prior's sigma = z_range / 6 = 1/30 per m, a third of mu = 1/10.
  mapping::ConvergenceOptions o;
  o.reference_every = 10;
  o.updates = 5;
  const auto r = mapping::runConvergenceExperiment(
      *scene_->camera, int(scene_->frames.size()),
      [&](int i) {
        mapping::ConvergenceFrame f = convergenceFrame(*scene_, i);
        f.depth_gt = cv::Mat(f.depth_gt.size(), CV_32FC1, cv::Scalar(10.0f));
        f.depth_prior = f.depth_gt.clone();
        return f;
      },
      o);
  ASSERT_GT(r.svo.curve[0].seeds, 0);
  EXPECT_NEAR(r.svo.curve[0].mean_sigma, 1.0 / 3.0, 1e-9);
  EXPECT_NEAR(r.cnn.curve[0].mean_sigma, 1.0 / 6.0, 1e-9);
}

TEST_F(RenderedSeeds, ARelativeConvergenceTestHoldsFarSeedsToTheSameAccuracy) {
  // The relative test sigma < mu / 50 instead of z_range / 50 (CNN-SVO's, for every seed). Every
  // converged seed then has sigma/mu under 2 % whatever its depth, and more of the CNN seeds end
  // within 2 % of the truth than with the absolute test (the default drive: 100 % against
  // 33.3 %, median 3 updates against 1; here 16 seeds, 100 % against 34.8 %; docs/BENCHMARKS.md).
  mapping::ConvergenceOptions o;
  o.reference_every = 10;
  o.updates = 5;
  o.filter.relative = mapping::RelativeConvergence::None;
  const auto read = [&](int i) { return convergenceFrame(*scene_, i); };
  const auto absolute = mapping::runConvergenceExperiment(*scene_->camera, int(scene_->frames.size()), read, o);
  EXPECT_FALSE(absolute.svo_own_test) << "one test for both priors";
  o.filter.relative = mapping::RelativeConvergence::All;
  o.filter.relative_threshold = 50;
  const auto relative = mapping::runConvergenceExperiment(*scene_->camera, int(scene_->frames.size()), read, o);
  std::cout << "CNN prior within 2 %: absolute " << 100 * absolute.cnn.accurate_fraction << " % of "
            << absolute.cnn.converged << " (median " << absolute.cnn.median_updates << " updates), relative "
            << 100 * relative.cnn.accurate_fraction << " % of " << relative.cnn.converged << " (median "
            << relative.cnn.median_updates << ")\n";
  ASSERT_GT(relative.cnn.converged, 10);
  EXPECT_GT(relative.cnn.accurate_fraction, absolute.cnn.accurate_fraction + 0.1);
  for (const auto& b : relative.cnn.by_depth) {
    if (b.converged > 0) {
      EXPECT_LT(b.median_sigma, 1.0 / 50) << b.min_m << " m";
    }
  }
}

TEST_F(RenderedSeeds, ReFedKeyframesGiveTheFirstUpdateTheirLongerBaseline) {
  // As the mapper does, the reference's seeds first meet the five keyframes before it, oldest
  // (5 m back) first, then the following frames. The same reference keyframes (frames 5 and 15)
  // without the re-fed keyframes: their first update comes from the next frame, 1 m ahead. With
  // five times the baseline the first measurement's depth error is smaller.
  mapping::ConvergenceOptions o;
  o.reference_every = 10;
  o.updates = 5;
  const int frames = int(scene_->frames.size());
  const auto shifted = [&](int i) { return convergenceFrame(*scene_, i + 5); };
  const auto following = mapping::runConvergenceExperiment(*scene_->camera, frames - 5, shifted, o);
  o.refeed_keyframes = 5;
  EXPECT_EQ(mapping::referenceKeyframes(frames, o), (std::vector<int>{5, 15}));
  const auto refed = mapping::runConvergenceExperiment(
      *scene_->camera, frames, [&](int i) { return convergenceFrame(*scene_, i); }, o);
  std::cout << "error after 1 update: CNN " << 100 * following.cnn.curve[1].mean_abs_error << " % -> "
            << 100 * refed.cnn.curve[1].mean_abs_error << " %, SVO " << 100 * following.svo.curve[1].mean_abs_error
            << " % -> " << 100 * refed.svo.curve[1].mean_abs_error << " %; CNN within 2 %: "
            << 100 * following.cnn.accurate_fraction << " % -> " << 100 * refed.cnn.accurate_fraction << " %\n";
  ASSERT_EQ(refed.reference_keyframes, 2);
  ASSERT_EQ(following.reference_keyframes, 2);
  EXPECT_EQ(refed.cnn.seeds, following.cnn.seeds) << "the same keyframes, the same seeds";
  EXPECT_EQ(refed.cnn.curve[0].mean_abs_error, following.cnn.curve[0].mean_abs_error) << "the same priors";
  EXPECT_LT(refed.cnn.curve[1].mean_abs_error, 0.8 * following.cnn.curve[1].mean_abs_error);
  // A seed may take up to 5 + 5 updates: the histogram and the curves run that far, each seed
  // in the bin of its own count (seeds after 6-10 updates were once filed under 5), so the
  // histogram's median is the reported one.
  for (const mapping::PriorConvergence* p : {&refed.cnn, &refed.svo}) {
    ASSERT_EQ(p->updates_histogram.size(), 10u);
    EXPECT_EQ(p->curve.size(), 11u);
    std::vector<int> counts;
    for (size_t k = 0; k < p->updates_histogram.size(); ++k) counts.insert(counts.end(), size_t(p->updates_histogram[k]), int(k) + 1);
    ASSERT_EQ(int(counts.size()), p->converged);
    if (counts.empty()) continue;
    const double median = counts.size() % 2 ? counts[counts.size() / 2]
                                            : 0.5 * (counts[counts.size() / 2 - 1] + counts[counts.size() / 2]);
    EXPECT_EQ(median, p->median_updates);
  }
  o.refeed_keyframes = 22;
  EXPECT_THROW(mapping::runConvergenceExperiment(
                   *scene_->camera, frames, [&](int i) { return convergenceFrame(*scene_, i); }, o),
               InputError)
      << "no reference keyframe has 22 keyframes before it and 5 frames after it";
}

TEST(ConvergenceExperiment, WrongAndAccurateAreTheIssuesFiveAndTwoPercent) {
  // Issue 6: "converged to the wrong depth (over 5 % error)", "within 2 % of ground truth".
  const mapping::ConvergenceOptions o;
  EXPECT_EQ(o.wrong_error, 0.05);
  EXPECT_EQ(o.accurate_error, 0.02);
}

TEST(Mapper, EveryParameterReachesItsOption) {
  config::VoParameters p;
  p.seed_convergence_sigma2_thresh = 77;
  p.seed_convergence_relative = "all";
  p.seed_convergence_relative_thresh = 31;
  p.seed_max_n_kfs = 4;
  p.grid_size = 26;
  p.n_pyr_levels = 3;
  p.fast_threshold = 17;
  p.triang_min_corner_score = 23;
  p.core_n_kfs_df = 6;
  p.core_n_kfs = 7;
  p.reproj_max_n_kfs = 12;
  p.loba_num_iter = 9;
  p.loba_thresh = 2.5;
  p.loba_robust_huber_width = 3;
  const mapping::MapperOptions o = mapping::mapperOptions(p, mapping::PriorKind::Svo);
  EXPECT_EQ(o.filter.prior, mapping::PriorKind::Svo);
  EXPECT_EQ(o.filter.convergence_threshold, 77);
  EXPECT_EQ(o.filter.relative, mapping::RelativeConvergence::All);
  EXPECT_EQ(o.filter.relative_threshold, 31);
  EXPECT_EQ(mapping::mapperOptions(config::cnnSvoParameters(), mapping::PriorKind::Cnn).filter.relative,
            mapping::RelativeConvergence::None);
  EXPECT_EQ(o.filter.max_n_kfs, 4);
  EXPECT_EQ(o.filter.cell_size, 26);
  EXPECT_EQ(o.filter.detector_levels, 3);
  EXPECT_EQ(o.filter.matcher.max_search_level, 2) << "levels 0 .. n_pyr_levels - 1";
  EXPECT_EQ(o.filter.fast_threshold, 17);
  EXPECT_EQ(o.filter.min_corner_score, 23);
  EXPECT_EQ(o.core_n_kfs_df, 6);
  EXPECT_EQ(o.core_n_kfs, 7);
  EXPECT_EQ(o.core_candidates, 12);
  EXPECT_EQ(o.ba.max_iterations, 9);
  EXPECT_EQ(o.ba.huber_px, 7.5) << "loba_thresh x loba_robust_huber_width";
  EXPECT_EQ(o.ba.outlier_px, 2.5);
  EXPECT_EQ(mapping::mapperOptions(p, mapping::PriorKind::Cnn).filter.prior, mapping::PriorKind::Cnn);
}

TEST(ConvergenceExperiment, ASeedHasOneTrueDepthOnlyWhereItsWholePatchDoes) {
  // A wall at 10 m whose right part, from column 100 on, is a pole at 5 m; the camera looks
  // straight at it. A seed's truth is judged over the square its bordered 8x8 patch covers at its
  // level: 5 px to each side at level 0, 10 at level 1, 40 at level 3.
  const geometry::PinholeCamera camera(200, 120, 100, 100, 100, 60);
  cv::Mat depth(120, 200, CV_32FC1, cv::Scalar(10.0f));
  depth.colRange(100, 200).setTo(5.0f);
  const Vec2 px(92, 60);  // 8 px left of the pole's edge
  const auto level0 = mapping::singleTrueDepth(depth, camera, px, 0);
  ASSERT_TRUE(level0.has_value());
  // Depth along the bearing: z / cos of the ray's angle to the axis.
  EXPECT_NEAR(*level0, 10.0 * std::sqrt(1.0 + 0.08 * 0.08), 1e-5);
  EXPECT_FALSE(mapping::singleTrueDepth(depth, camera, px, 1)) << "its level-1 patch reaches the pole";
  EXPECT_FALSE(mapping::singleTrueDepth(depth, camera, Vec2(60, 60), 3)) << "level 3: 40 px to the pole";
  EXPECT_TRUE(mapping::singleTrueDepth(depth, camera, Vec2(55, 60), 2)) << "level 2: 20 px, inside the wall";
  // Within 2 %: a gentle slope passes over 11 px, not over 21; the border and the sky give nothing.
  cv::Mat slope(120, 200, CV_32FC1);
  for (int x = 0; x < 200; ++x) slope.col(x).setTo(float(10.0 * (1.0 + 0.0015 * x)));
  EXPECT_TRUE(mapping::singleTrueDepth(slope, camera, Vec2(50, 60), 0)) << "1.4 % over 11 px";
  EXPECT_FALSE(mapping::singleTrueDepth(slope, camera, Vec2(50, 60), 1)) << "2.8 % over 21 px";
  EXPECT_FALSE(mapping::singleTrueDepth(depth, camera, Vec2(3, 60), 0));
  depth.at<float>(60, 50) = std::numeric_limits<float>::infinity();
  EXPECT_FALSE(mapping::singleTrueDepth(depth, camera, Vec2(52, 60), 0));
}

TEST(ConvergenceExperiment, AFrameOfTheWrongSizeIsAnInputError) {
  const auto camera = synth::kittiLikeCamera(64, 32);
  const auto read = [&](int i) {
    mapping::ConvergenceFrame f;
    f.image = cv::Mat(32, 64, CV_8UC1, cv::Scalar(100));
    f.depth_gt = cv::Mat(i == 0 ? 16 : 32, 64, CV_32FC1, cv::Scalar(5.0f));
    f.depth_prior = f.depth_gt.clone();
    return f;
  };
  mapping::ConvergenceOptions o;
  o.updates = 2;
  try {
    mapping::runConvergenceExperiment(camera, 4, read, o);
    FAIL() << "no error";
  } catch (const InputError& e) {
    EXPECT_EQ(e.source(), "frame 0");
    EXPECT_EQ(e.field(), "ground-truth depth");
    EXPECT_NE(e.expected().find("64x32"), std::string::npos) << e.what();
  }
  EXPECT_THROW(mapping::runConvergenceExperiment(camera, 2, read, o), InputError) << "too few frames";
}

// ---------------------------------------------------------------- full monocular VO

namespace {
struct VoFigures {
  double ate_fraction = 0, scale = 0;
  int failures = 0;
  mapping::VoRun run;
};

// The drive's frames with the simulated network's depth, as runMonocularVo reads them (`d` and
// `simulated` must outlive the access).
tracking::SequenceAccess simulatedSequence(const test::RenderedDrive& d,
                                           const depth::SimulatedDepthPredictor& simulated) {
  tracking::SequenceAccess seq;
  seq.count = int(d.frames.size());
  seq.read = [&d, &simulated](int i, cv::Mat& image, cv::Mat& depth, SE3& T) {
    image = d.frames[size_t(i)].image;
    depth = simulated.degrade(d.frames[size_t(i)].depth, i);
    T = d.options.poses[size_t(i)];
  };
  return seq;
}

VoFigures runVoOnDrive(const Scene& scene, mapping::PriorKind prior) {
  const depth::SimulatedDepthPredictor simulated;
  const tracking::SequenceAccess seq = simulatedSequence(scene, simulated);
  VoFigures f;
  f.run = mapping::runMonocularVo(scene.camera, config::cnnSvoParameters(), prior, seq);
  std::vector<Vec3> est, ref;
  for (const auto& t : f.run.tracking.frames)
    if (t.report.result != tracking::FrameResult::Failure) {
      est.push_back(t.report.T_world_cam.translation());
      ref.push_back(t.T_world_cam_true.translation());
    }
  const eval::PositionError e = eval::alignedPositionError(est, ref, true);
  f.ate_fraction = e.rmse / f.run.tracking.path_length_m;
  f.scale = e.alignment.scale;
  f.failures = f.run.tracking.failures;
  return f;
}
}  // namespace

TEST(MonocularVo, CnnPriorTracksTheDriveAtTheNetworksScaleAndBeatsTheSvoPrior) {
  // 100 frames at 10 m/s (99 m of curves), depth prior from the simulated network (8 % scale
  // error by design): the map takes about the prior's scale, so Sim3 alignment finds about
  // 1 / 1.08 = 0.926 (measured 0.912: 1.08 x 0.912 = 0.985; under the CNN seeds' relative test
  // 0.897, 1.08 x 0.897 = 0.969, where far seeds converge later and less at the prior's depth).
  const Scene scene = renderScene(100);
  const VoFigures cnn = runVoOnDrive(scene, mapping::PriorKind::Cnn);
  const VoFigures svo = runVoOnDrive(scene, mapping::PriorKind::Svo);
  std::cout << "CNN prior: ATE " << 100 * cnn.ate_fraction << " % of the path, scale " << cnn.scale
            << ", failures " << cnn.failures << ", " << cnn.run.mapping.seeds_converged
            << " seeds converged, " << cnn.run.map_points << " points\n"
            << "SVO prior: ATE " << 100 * svo.ate_fraction << " %, scale " << svo.scale
            << ", failures " << svo.failures << "\n";
  EXPECT_EQ(cnn.failures, 0);
  // Measured 0.029 % with local BA on every keyframe (0.007 % in an earlier build; 0.22 % without
  // BA): bound 0.1 % of the path.
  EXPECT_LT(cnn.ate_fraction, 0.001);
  EXPECT_NEAR(cnn.scale * 1.08, 1.0, 0.03);
  EXPECT_GT(cnn.run.mapping.seeds_converged, 1000) << "the map grows from converged seeds";
  EXPECT_LT(cnn.ate_fraction, svo.ate_fraction) << "the paper's effect: the CNN prior maps better";
}

TEST(MonocularVo, ThinningTrackingOfTheFirstKeyframeMakesTheSecondKeyframeEarly) {
  // The first map's points carry the depth prior's errors, so the matches against the first
  // keyframe thin out as the car moves on, and may fall below quality_min_fts before the points
  // moved 20 px. That frame becomes the second keyframe instead of a lost frame and a restarted
  // map. Since the first map takes the corners the tracker can match (levels 0-1), no scene of
  // 1-60 thins below CNN-SVO's 50 any more (scene 8 keeps the fewest: 54 at frame 4, 45 before),
  // so the test raises quality_min_fts to 60 on scene 8. (Under the CNN seeds' relative test,
  // seed_convergence_relative: cnn, the second keyframe's points come later: at 60, 13 of
  // scenes 1-60 lose a frame after it, none with CNN-SVO's; docs/BENCHMARKS.md.)
  config::VoParameters parameters = config::cnnSvoParameters();
  parameters.quality_min_fts = 60;
  for (const std::uint32_t seed : {8u}) {
    SCOPED_TRACE("scene seed " + std::to_string(seed));
    const test::RenderedDrive d = test::renderBenchmarkScene(seed, 7);
    const std::vector<synth::DriveFrame>& frames = d.frames;
    const depth::SimulatedDepthPredictor simulated;
    const tracking::SequenceAccess seq = simulatedSequence(d, simulated);
    const mapping::VoRun run = mapping::runMonocularVo(std::make_shared<geometry::PinholeCamera>(d.options.camera),
                                                       parameters, mapping::PriorKind::Cnn, seq);
    ASSERT_EQ(run.tracking.frames.size(), frames.size());
    int second_keyframe = -1, matches = 0;
    for (size_t i = 0; i < frames.size(); ++i) {
      const tracking::FrameReport& r = run.tracking.frames[i].report;
      EXPECT_NE(r.result, tracking::FrameResult::Failure) << "frame " << i << ": " << r.failure;
      if (i > 0) {
        EXPECT_NE(r.stage, tracking::Stage::FirstFrame) << "frame " << i << ": the map restarted";
      }
      if (i > 0 && r.result == tracking::FrameResult::Keyframe && second_keyframe < 0) {
        second_keyframe = int(i);
        matches = r.reprojected_matches;
      }
    }
    std::cout << "seed " << seed << ": second keyframe at frame " << second_keyframe << " with " << matches
              << " matches\n";
    EXPECT_GT(second_keyframe, 0) << "the first map formed";
    EXPECT_LT(matches, parameters.quality_min_fts) << "when its tracking thinned out";
  }
}

TEST(MonocularVo, ADepthPriorRecoveryKeepsTheMapsScale) {
  // The benchmark's scene 46 with SVO's seed prior: frame 4 is lost,
  // frame 5 is recovered on points from frame 4's depth prior, and every step after it keeps
  // the map's scale: the depth prior's, 1.08 here. The recovery keyframe shares a few points
  // with the older map; left free, local BA let those few drag the new part of the map (scene
  // 34, used until the seeds' one-pixel error in inverse depth kept its frames tracked: a step
  // of 1.21 times the true one; scene 11 went on at 2.6 times the true speed). Here the steps
  // stay within 0.1 of 1.08 either way; BundleAdjustment.KeyframesHoldingARecoverysGaugeStayFixed
  // checks that the recovery's keyframes hold the gauge (Frame::holdsGauge).
  const test::RenderedDrive d = test::renderBenchmarkScene(46, 10);
  const depth::SimulatedDepthPredictor simulated;
  const tracking::SequenceAccess seq = simulatedSequence(d, simulated);
  const mapping::VoRun run = mapping::runMonocularVo(std::make_shared<geometry::PinholeCamera>(d.options.camera),
                                                     config::cnnSvoParameters(), mapping::PriorKind::Svo, seq);
  const auto& frames = run.tracking.frames;
  ASSERT_EQ(frames.size(), d.frames.size());
  int recovered = -1;
  for (size_t i = 0; i < frames.size(); ++i)
    if (frames[i].report.recovery == tracking::FrameReport::Recovery::DepthPrior) recovered = int(i);
  ASSERT_GT(recovered, 0) << "the scene no longer loses a frame: pick another";
  for (size_t i = size_t(recovered); i < frames.size(); ++i) {
    const double step = (frames[i].report.T_world_cam.translation() - frames[i - 1].report.T_world_cam.translation()).norm();
    const double truth = (frames[i].T_world_cam_true.translation() - frames[i - 1].T_world_cam_true.translation()).norm();
    std::cout << "frame " << i << ": step " << step / truth << " of the true one\n";
    EXPECT_NEAR(step / truth, 1.08, 0.1) << "frame " << i;
  }
}

TEST_F(RenderedSeeds, SeedsLiveForMaxNKfsKeyframesAndDieWithTheirKeyframe) {
  // Issue 6's seed life cycle, as rpg_svo counts it: a keyframe's seeds are updated by the
  // frames up to the 4th keyframe after it (max_n_kfs 3; that keyframe measures them before
  // its own seeds raise the count) and dropped at the next update; the seeds of a keyframe the
  // map removes are dropped at the next update (no point may be anchored in a removed keyframe).
  mapping::DepthFilterOptions o;
  o.convergence_threshold = 1e9;  // nothing converges: the count is the life cycle's alone
  o.relative_threshold = 1e9;
  mapping::DepthFilter filter(o);
  map::Map map;
  const auto seedsOf = [&](int keyframe_id) {
    return std::count_if(filter.seeds().begin(), filter.seeds().end(),
                         [&](const mapping::Seed& s) { return s.keyframe_id == keyframe_id; });
  };
  // Keyframes at frames 10, 11, ...: each measures the older seeds, then gets its own.
  std::vector<std::shared_ptr<map::Frame>> keyframes;
  const auto addKeyframe = [&](int frame) {
    auto kf = scene_->frame(frame);
    map.addKeyframe(kf);
    filter.updateSeeds(*kf, map);
    filter.addKeyframe(kf, 15.0, 2.0, cv::Mat());
    keyframes.push_back(kf);
  };
  addKeyframe(10);
  const auto first = seedsOf(10);
  ASSERT_GT(first, 50);
  for (int frame = 11; frame <= 14; ++frame) addKeyframe(frame);  // the 4 keyframes after it
  EXPECT_EQ(seedsOf(10), first) << "alive through max_n_kfs keyframes";
  const auto after = filter.updateSeeds(*scene_->frame(15), map);
  EXPECT_EQ(seedsOf(10), 0);
  EXPECT_GE(after.dropped, int(first));
  EXPECT_GT(seedsOf(11), 0);
  // The map drops keyframe 12: its seeds go at the next frame, the others stay.
  const auto of12 = seedsOf(12), of13 = seedsOf(13);
  ASSERT_GT(of12, 0);
  map.removeKeyframe(keyframes[2].get());
  const auto stats = filter.updateSeeds(*scene_->frame(16), map);
  EXPECT_EQ(seedsOf(12), 0);
  EXPECT_EQ(seedsOf(13), of13);
  EXPECT_GE(stats.dropped, int(of12));
  EXPECT_EQ(stats.converged(), 0);
}

TEST_F(RenderedSeeds, AnOlderKeyframeSeededAfterANewerOneGetsTheSameSeeds) {
  // Threaded, a dropped request's keyframe (14) is seeded at once with the SVO prior while the
  // older keyframe 13's depth map is still in the network. Keyframe 13's seeds must be what
  // they are where 14 is a plain frame measuring them once: the same cells (where older seeds
  // matched in 13 stay blocked) and the same measurements (14 once, among the frames since;
  // not re-fed as a previous keyframe too), whatever order 13 and 14 are seeded in. And
  // keyframe 14's seeds are re-fed 13 though it is not seeded yet (the converged counts of the
  // two orders agree). Keyframes 10-14, the SVO prior, no BA.
  enum class Order { FrameAfter, InOrder, OutOfOrder };
  const auto seedsOf13 = [&](Order order) {
    map::Map map;
    mapping::MapperOptions o;
    o.ba.max_iterations = 0;
    mapping::Mapper mapper(map, o);
    std::vector<std::shared_ptr<map::Frame>> kfs;
    for (int frame = 10; frame <= 14; ++frame) {
      kfs.push_back(scene_->frame(frame));
      if (frame == 14 && order == Order::FrameAfter) break;  // a plain frame
      map.addKeyframe(kfs.back());
      mapper.keyframeAdded(kfs.back());
      if (frame <= 12) mapper.keyframeDepth(kfs.back(), cv::Mat());
    }
    if (order == Order::OutOfOrder) mapper.keyframeDepth(kfs[4], cv::Mat());
    mapper.keyframeDepth(kfs[3], cv::Mat(), {kfs[4]});
    if (order == Order::InOrder) mapper.keyframeDepth(kfs[4], cv::Mat());
    EXPECT_EQ(mapper.stats().depth_out_of_order, order == Order::OutOfOrder ? 1 : 0);
    std::vector<std::pair<int, int>> px_updates;  // of keyframe 13's seeds left
    for (const auto& seed : mapper.depthFilter().seeds())
      if (seed.keyframe_id == 13) px_updates.emplace_back(int(seed.px.x()) * 10000 + int(seed.px.y()), seed.updates);
    std::sort(px_updates.begin(), px_updates.end());
    return std::make_pair(px_updates, mapper.stats().seeds_converged);
  };
  const auto reference = seedsOf13(Order::FrameAfter), in_order = seedsOf13(Order::InOrder),
             out_of_order = seedsOf13(Order::OutOfOrder);
  ASSERT_GT(reference.first.size(), 10u);  // measured 18: most cells hold older seeds
  EXPECT_EQ(in_order.first, reference.first);
  EXPECT_EQ(out_of_order.first, reference.first);
  EXPECT_EQ(out_of_order.second, in_order.second);
}

namespace {
// A mapper re-feeding `refeed` previous keyframes (core_n_kfs_df) to each new one's seeds, fed
// the keyframes at frames 10-16 of the drive with the SVO prior and no BA; the map beside it.
struct ReFeedRun {
  map::Map map;
  mapping::MapperOptions options;
  std::unique_ptr<mapping::Mapper> mapper;
};
std::unique_ptr<ReFeedRun> mapFrames10To16(const Scene& scene, int refeed) {
  auto run = std::make_unique<ReFeedRun>();
  run->options.core_n_kfs_df = refeed;
  run->options.ba.max_iterations = 0;
  run->mapper = std::make_unique<mapping::Mapper>(run->map, run->options);
  for (int frame = 10; frame <= 16; ++frame) {
    auto kf = scene.frame(frame);
    run->map.addKeyframe(kf);
    run->mapper->addKeyframe(kf, cv::Mat());
  }
  return run;
}
}  // namespace

TEST_F(RenderedSeeds, TheMapperReFeedsThePreviousKeyframesToNewSeeds) {
  // Issue 6 item 4: a new keyframe's seeds are measured at once by the core_n_kfs_df (5)
  // keyframes before it, oldest first; with 0 by the following frames only.
  for (const int refeed : {5, 0}) {
    SCOPED_TRACE(refeed);
    const mapping::MapperStats stats = mapFrames10To16(*scene_, refeed)->mapper->stats();
    EXPECT_EQ(stats.keyframes, 7);
    EXPECT_GT(stats.seeds_created, 7 * 50);
    if (refeed > 0) {
      EXPECT_GT(stats.refeed_updates, stats.seeds_created / 2) << "most new seeds measured by an older keyframe";
    } else {
      EXPECT_EQ(stats.refeed_updates, 0);
    }
  }
}

TEST_F(RenderedSeeds, TheMapperReFeedsExactlyTheCoreKeyframesBeforeTheNewOneOldestFirst) {
  // The count and the order pinned: the newest keyframe's seeds, right after the mapper seeded
  // them, equal bit for bit the seeds at their pixels in a lone filter fed the
  // min(R, available) keyframes before it oldest first, and differ from one fed them newest
  // first or one keyframe short (the filter's update does not commute). The mapper seeds only
  // the cells its older seeds leave free, the lone filter every cell, so the two detect partly
  // different corners: the seeds at the pixels both have are compared. The frames carry no
  // tracked points, so the prior is the mapper's 10 m / 1 m fallback.
  const int newest = 16;  // mapFrames10To16's last keyframe
  using SeedState = std::array<double, 4>;  // mu, sigma2, a, b
  using Seeds = std::map<std::pair<double, double>, SeedState>;
  const auto seedsOfNewest = [](const mapping::DepthFilter& filter) {
    Seeds out;
    for (const auto& s : filter.seeds())
      if (s.keyframe_id == newest) out[{s.px.x(), s.px.y()}] = {s.mu, s.sigma2, s.a, s.b};
    return out;
  };
  // A lone filter: keyframe `newest` seeded, then fed `previous` (frame ids) in the order given;
  // its seeds at those pixels of `at` it has.
  const auto lone = [&](const mapping::DepthFilterOptions& options, const std::vector<int>& previous, const Seeds& at) {
    map::Map map;
    mapping::DepthFilter filter(options);
    const auto kf = scene_->frame(newest);
    map.addKeyframe(kf);
    filter.addKeyframe(kf, 10.0, 0.5 * 1.0, cv::Mat());
    for (const int id : previous) filter.updateSeeds(*scene_->frame(id), map, /*newest_only=*/true);
    const Seeds all = seedsOfNewest(filter);
    Seeds out;
    for (const auto& [px, state] : at)
      if (const auto it = all.find(px); it != all.end()) out[px] = it->second;
    return out;
  };
  for (const int refeed : {1, 3, 5, 8}) {
    SCOPED_TRACE(refeed);
    const auto run = mapFrames10To16(*scene_, refeed);
    const mapping::MapperOptions& o = run->options;
    const Seeds mapped = seedsOfNewest(run->mapper->depthFilter());
    std::vector<int> oldest_first;  // the min(refeed, 6) keyframes before the newest
    for (int id = std::max(10, newest - refeed); id < newest; ++id) oldest_first.push_back(id);
    const Seeds want = lone(o.filter, oldest_first, mapped);
    Seeds got;  // the mapper's seeds at the pixels the lone filter has too
    for (const auto& [px, state] : want) got[px] = mapped.at(px);
    std::printf("refeed %d: the mapper's newest keyframe has %zu seeds, %zu at pixels the lone filter has\n", refeed,
                mapped.size(), got.size());
    ASSERT_GE(got.size(), 5u);
    ASSERT_GE(2 * got.size(), mapped.size());
    EXPECT_EQ(got, want);
    // Another order or count changes the state of some seed both filters still hold.
    const auto someStateDiffers = [&](const Seeds& other) {
      int common = 0;
      bool differs = false;
      for (const auto& [px, state] : got)
        if (const auto it = other.find(px); it != other.end()) {
          ++common;
          differs = differs || it->second != state;
        }
      return common > 0 && differs;
    };
    EXPECT_TRUE(someStateDiffers(lone(o.filter, std::vector<int>(oldest_first.begin() + 1, oldest_first.end()), got)))
        << "one keyframe short";
    if (oldest_first.size() >= 2) {
      const std::vector<int> newest_first(oldest_first.rbegin(), oldest_first.rend());
      EXPECT_TRUE(someStateDiffers(lone(o.filter, newest_first, got))) << "newest first";
    }
  }
}

namespace {
// The frame `i` of the drive with its pose but a uniform grey image: no patch can match on it.
std::shared_ptr<map::Frame> greyFrame(const Scene& scene, int i) {
  const cv::Mat& like = scene.frames[size_t(i)].image;
  auto f = std::make_shared<map::Frame>(1000 + i, i, scene.camera, cv::Mat(like.size(), like.type(), cv::Scalar(128)), 5);
  f->setPose(scene.options.poses[size_t(i)].inverse());
  return f;
}
}  // namespace

TEST_F(RenderedSeeds, TheMatcherRefusesAScoreAboveItsThresholdAndASegmentPastItsStepCap) {
  // The pair 0 -> 1 with SVO's wide prior: every search that scanned its segment and found a
  // match is repeated with a threshold no score can pass (0) and with a cap of 5 steps; both
  // must refuse it (the threshold and the cap were pinned only by the VO's end-to-end figures).
  image::DetectorOptions d;
  const image::FeatureGrid grid(scene_->camera->width(), scene_->camera->height(), d.cell_size);
  const auto kf = scene_->frame(0), cur = scene_->frame(1);
  mapping::Seed s;
  const mapping::SeedPrior p = mapping::svoPrior(12.0, 2.0);
  s.mu = p.mu;
  s.sigma2 = p.sigma2;
  int scanned = 0, refused_by_score = 0, refused_by_cap = 0;
  for (const auto& c : image::detectFeatures(kf->pyramid(), d, grid)) {
    const Vec3 f = kf->camera().unproject(c.px);
    const auto search = [&](const mapping::EpipolarMatcherOptions& o) {
      return mapping::findEpipolarMatchDirect(*kf, *cur, c.px, f, c.level, 1 / s.mu, s.searchMinDepth(),
                                              s.searchMaxDepth(), o);
    };
    const auto found = search({}).match;
    if (!found || found->steps <= 5) continue;  // scanned more positions than the cap below
    ++scanned;
    // A score over the threshold is a search that found nothing (an outlier for the filter);
    // a segment over the cap is no search at all (no measurement).
    mapping::EpipolarMatcherOptions strict;
    strict.max_zmssd = 0;
    refused_by_score += search(strict).failure == mapping::EpipolarFailure::NoMatch;
    mapping::EpipolarMatcherOptions capped;
    capped.max_epi_search_steps = 5;
    refused_by_cap += search(capped).failure == mapping::EpipolarFailure::NotSearched;
  }
  ASSERT_GT(scanned, 50);
  EXPECT_EQ(refused_by_score, scanned);
  EXPECT_EQ(refused_by_cap, scanned);
}

TEST_F(RenderedSeeds, AnIntervalReachingBehindTheCameraIsSearchedInFrontOfIt) {
  // Keyframe 0 and frame 4, 4 m ahead: a seed of a point beyond 12 m whose interval starts at
  // 1 m reaches behind the current camera. Its part in front, up to the image border, still
  // holds the true match; the whole segment projected as it is would not (the near end lands on
  // the far side of the epipole), and refusing the search loses it.
  image::DetectorOptions d;
  const image::FeatureGrid grid(scene_->camera->width(), scene_->camera->height(), d.cell_size);
  const auto kf = scene_->frame(0), cur = scene_->frame(4);
  const cv::Mat& gt = scene_->frames[0].depth;
  const SE3 T_cur_kf = cur->T_cam_world() * kf->T_world_cam();
  const double diagonal = std::hypot(cur->camera().width(), cur->camera().height());
  int tried = 0, found_true = 0, found_wrong = 0;
  for (const auto& c : image::detectFeatures(kf->pyramid(), d, grid)) {
    const auto truth = smoothTrueDepth(gt, *kf, c.px);
    if (!truth || *truth < 12) continue;
    const Vec3 f = kf->camera().unproject(c.px);
    const Vec2 px_true = cur->camera().project(T_cur_kf * (f * *truth));
    if (!patchInside(*kf, c.px, c.level) || !patchInside(*cur, px_true, c.level)) continue;
    ASSERT_LT((T_cur_kf * f).z(), 0.0) << "the interval's near end (1 m) lies behind the current camera";
    ++tried;
    const auto m = mapping::findEpipolarMatchDirect(*kf, *cur, c.px, f, c.level, 1.02 * *truth, 1.0,
                                                    1.5 * *truth).match;
    if (!m) continue;
    EXPECT_LE(m->epi_length_px, diagonal / double(1 << m->search_level)) << "clipped to the image";
    ((m->px_cur - px_true).norm() < double(1 << m->search_level) ? found_true : found_wrong)++;
  }
  std::cout << tried << " seeds reaching behind the camera: " << found_true << " true, " << found_wrong
            << " wrong\n";
  // Measured 47 seeds, 41 true and 6 wrong; the same seeds searched over the interval's part in
  // front only ([0.8, 1.5] x the truth): 42 and 5.
  ASSERT_GT(tried, 30);
  EXPECT_GE(found_true, 0.8 * tried);
  EXPECT_LE(found_wrong, 0.15 * tried);
}

TEST_F(RenderedSeeds, NoSeedIsMadeInACellWhereTheKeyframeTracksAPoint) {
  // SVO's depth filter blocks the cells of the keyframe's features with points: those are
  // mapped already. The same keyframe with points in ten cells that held seeds: those ten
  // cells get none.
  const mapping::DepthFilterOptions o;
  const auto cellOf = [&](const Vec2& px) {
    return std::pair{int(px.x()) / o.cell_size, int(px.y()) / o.cell_size};
  };
  mapping::DepthFilter fresh(o);
  ASSERT_GT(fresh.addKeyframe(scene_->frame(10), 15.0, 2.0, cv::Mat()), 50);
  std::set<std::pair<int, int>> blocked;
  const auto tracked = scene_->frame(10);
  for (const auto& s : fresh.seeds()) {
    if (blocked.size() == 10) break;
    if (!blocked.insert(cellOf(s.px)).second) continue;
    tracked->addFeature(s.px, 0, 1.0).point = std::make_shared<map::MapPoint>();
  }
  mapping::DepthFilter filter(o);
  filter.addKeyframe(tracked, 15.0, 2.0, cv::Mat());
  for (const auto& s : filter.seeds()) EXPECT_EQ(blocked.count(cellOf(s.px)), 0u) << s.px.transpose();
  // (At most 200 seeds a keyframe: the blocked cells' share goes to the next strongest corners.)
  EXPECT_GE(filter.seeds().size(), fresh.seeds().size() - 10);
}

TEST_F(RenderedSeeds, AFailedSearchCountsAsAnOutlierAndASeedOutOfViewIsLeftAsItWas) {
  // SVO's updateSeeds: a seed whose search fails gets b + 1 and nothing else; a seed whose
  // point lies behind the current camera or outside its image, or of the frame's own keyframe,
  // is not searched and not changed.
  mapping::DepthFilter filter;
  map::Map map;
  const auto kf = scene_->frame(10);
  map.addKeyframe(kf);
  ASSERT_GT(filter.addKeyframe(kf, 15.0, 2.0, cv::Mat()), 50);
  const std::vector<mapping::Seed> before = filter.seeds();
  const auto expectOnly = [&](double b_added) {
    ASSERT_EQ(filter.seeds().size(), before.size());
    for (size_t i = 0; i < before.size(); ++i) {
      const mapping::Seed &was = before[i], &now = filter.seeds()[i];
      EXPECT_EQ(now.id, was.id);
      EXPECT_EQ(now.a, was.a);
      EXPECT_EQ(now.b, was.b + b_added);
      EXPECT_EQ(now.mu, was.mu);
      EXPECT_EQ(now.sigma2, was.sigma2);
      EXPECT_EQ(now.updates, was.updates);
    }
  };
  // The keyframe itself (the mapper may see its depth map, its seeds, before the keyframe's own
  // update pass): it would match every seed at its own pixel, with no baseline; none is measured.
  const auto own = filter.updateSeeds(*kf, map);
  EXPECT_EQ(own.updated + own.failed_matches + own.skipped + own.converged() + own.dropped, 0);
  expectOnly(0);
  // The next frame's pose with its image turned around: every point behind the camera.
  auto behind = greyFrame(*scene_, 11);
  behind->setPose(SE3(SO3::exp(Vec3(0, M_PI, 0)), Vec3::Zero()) * scene_->frame(11)->T_cam_world());
  const auto skipped = filter.updateSeeds(*behind, map);
  EXPECT_EQ(skipped.skipped, int(before.size()));
  expectOnly(0);
  // The next frame's pose over a uniform image: the searches fail (all but the few seeds whose
  // patch has so little texture that a flat patch passes the ZMSSD threshold, as in SVO).
  const auto failed = filter.updateSeeds(*greyFrame(*scene_, 11), map);
  EXPECT_EQ(failed.skipped + failed.failed_matches + failed.updated, int(before.size()));
  EXPECT_GT(failed.failed_matches, int(before.size()) * 9 / 10);
  ASSERT_EQ(filter.seeds().size(), before.size());
  int outliers = 0;
  for (size_t i = 0; i < before.size(); ++i) {
    const mapping::Seed &was = before[i], &now = filter.seeds()[i];
    if (now.updates != was.updates) continue;  // matched: fused as a measurement
    EXPECT_TRUE(now.b == was.b || now.b == was.b + 1) << "seed " << i;
    EXPECT_EQ(now.a, was.a);
    EXPECT_EQ(now.mu, was.mu);
    EXPECT_EQ(now.sigma2, was.sigma2);
    outliers += now.b == was.b + 1;
  }
  EXPECT_EQ(outliers, failed.failed_matches);
  // A search the geometry does not allow (here every segment over a step cap of 1) is no
  // measurement: counted as skipped, b unchanged (SVO adds one, as for a failed search).
  mapping::DepthFilterOptions capped;
  capped.matcher.max_epi_search_steps = 1;
  mapping::DepthFilter capped_filter(capped);
  ASSERT_EQ(capped_filter.addKeyframe(kf, 15.0, 2.0, cv::Mat()), int(before.size()));
  const auto unsearched = capped_filter.updateSeeds(*scene_->frame(11), map);
  EXPECT_GT(unsearched.skipped, int(before.size()) * 9 / 10);
  ASSERT_EQ(capped_filter.seeds().size(), before.size());
  int not_fused = 0, b_unchanged = 0;  // of the seeds no measurement was fused into
  for (size_t i = 0; i < before.size(); ++i) {
    const mapping::Seed& now = capped_filter.seeds()[i];
    if (now.updates != before[i].updates) continue;
    ++not_fused;
    b_unchanged += now.b == before[i].b;
  }
  EXPECT_EQ(b_unchanged, not_fused - unsearched.failed_matches);
  EXPECT_GE(b_unchanged, unsearched.skipped);
}

TEST_F(RenderedSeeds, ReFeedingUpdatesOnlyTheNewestKeyframesSeeds) {
  // updateSeeds(frame, map, newest_only) is how the mapper re-feeds previous keyframes to a new
  // keyframe's seeds: the older seeds were measured by those frames already and must not fuse
  // them twice.
  mapping::DepthFilter filter;
  map::Map map;
  const auto first = scene_->frame(10), second = scene_->frame(12);
  for (const auto& kf : {first, second}) {
    map.addKeyframe(kf);
    filter.addKeyframe(kf, 15.0, 2.0, cv::Mat());
  }
  const std::vector<mapping::Seed> before = filter.seeds();
  filter.updateSeeds(*greyFrame(*scene_, 11), map, /*newest_only=*/true);  // every search fails
  int newest_failed = 0, older = 0;
  for (const mapping::Seed& was : before) {
    const auto now = std::find_if(filter.seeds().begin(), filter.seeds().end(),
                                  [&](const mapping::Seed& s) { return s.id == was.id; });
    ASSERT_NE(now, filter.seeds().end());
    if (was.keyframe_id == first->id()) {
      ++older;
      EXPECT_EQ(now->b, was.b) << "an older keyframe's seed was measured";
    } else {
      newest_failed += now->b == was.b + 1;
    }
  }
  EXPECT_GT(older, 50);
  EXPECT_GT(newest_failed, 20);
}

TEST_F(RenderedSeeds, AKeyframeOfAMapGivenUpDoesNotMeasureTheNewMapsSeeds) {
  // A restarted initialisation empties the map (Map::reset) and starts it again from the failed
  // frame; the mapper's list of recent keyframes once kept the old map's, and re-fed them to
  // the new first keyframe's seeds. Kept, the earlier keyframe measures the later one's seeds.
  for (const bool restarted : {false, true}) {
    map::Map map;
    mapping::Mapper mapper(map, mapping::MapperOptions{});
    const auto first = scene_->frame(10), second = scene_->frame(12);
    map.addKeyframe(first);
    mapper.addKeyframe(first, cv::Mat());
    if (restarted) map.reset();
    map.addKeyframe(second);
    mapper.addKeyframe(second, cv::Mat());
    const auto stats = mapper.stats();
    EXPECT_GT(stats.seeds_created, 100);
    if (restarted) {
      EXPECT_EQ(stats.refeed_updates, 0) << "the given-up keyframe measured the new seeds";
    } else {
      EXPECT_GT(stats.refeed_updates, 20) << "the case the test compares with";
    }
  }
}

TEST_F(RenderedSeeds, TheMapperSeedsFromHalfTheKeyframesNearestPointAndItsMedianDepth) {
  // SVO's frame handler passes d_min = 0.5 x the keyframe's minimum scene depth (and the
  // median) to the depth filter: with the SVO prior every seed has mu = 1 / median and
  // z_range = 1 / (0.5 min). Three points 8, 12 and 20 m in front of the keyframe.
  map::Map map;
  mapping::Mapper mapper(map, mapping::MapperOptions{});
  auto kf = scene_->frame(10);
  for (const double z : {8.0, 12.0, 20.0}) {
    map::Feature& f = kf->addFeature(Vec2(100 + 10 * z, 100), 0, 50);
    f.point = std::make_shared<map::MapPoint>();
    f.point->position_world = kf->T_world_cam() * (f.bearing / f.bearing.z() * z);
  }
  map.addKeyframe(kf);
  mapper.addKeyframe(kf, cv::Mat());
  const auto& seeds = mapper.depthFilter().seeds();
  ASSERT_GT(seeds.size(), 50u);
  for (const auto& s : seeds) {
    EXPECT_NEAR(s.mu, 1.0 / 12.0, 1e-12);
    EXPECT_NEAR(s.z_range, 1.0 / 4.0, 1e-12);
  }
}
