// Feature alignment and the affine patch warp on images with known sub-pixel shifts and warps.
#include <gtest/gtest.h>

#include <opencv2/imgproc.hpp>
#include <array>
#include <random>

#include "cnnsvo/image/feature_detection.hpp"
#include "cnnsvo/tracking/affine_warp.hpp"

using namespace cnnsvo;
using geometry::Vec2;
using tracking::WarpedPatch;

namespace {
// A continuous texture: a sum of plane waves of random direction and wavelength (12-40 px), so
// that shifted and affinely warped images are exact samples of the warped function (no
// resampling in the test itself). Content at p appears at A p + b.
class WaveTexture {
 public:
  explicit WaveTexture(unsigned seed) {
    std::mt19937 rng(seed);
    std::uniform_real_distribution<double> angle(0, 2 * M_PI), wavelength(12, 40), phase(0, 6.3);
    for (int i = 0; i < 6; ++i) {
      const double a = angle(rng), k = 2 * M_PI / wavelength(rng);
      waves_.push_back({k * std::cos(a), k * std::sin(a), phase(rng)});
    }
  }
  double at(const Vec2& p) const {
    double v = 128;
    for (const auto& w : waves_) v += 40.0 * std::sin(w[0] * p.x() + w[1] * p.y() + w[2]);
    return v;
  }
  cv::Mat render(int w, int h, const Eigen::Matrix2d& A = Eigen::Matrix2d::Identity(),
                 const Vec2& b = Vec2::Zero()) const {
    const Eigen::Matrix2d Ai = A.inverse();
    cv::Mat img(h, w, CV_8UC1);
    for (int y = 0; y < h; ++y)
      for (int x = 0; x < w; ++x)
        img.at<uchar>(y, x) = cv::saturate_cast<uchar>(at(Ai * (Vec2(x, y) - b)));
    return img;
  }

 private:
  std::vector<std::array<double, 3>> waves_;
};

cv::Mat smoothTexture(int w, int h, unsigned seed) { return WaveTexture(seed).render(w, h); }

cv::Mat warpImage(unsigned seed, int w, int h, const Eigen::Matrix2d& A, const Vec2& b) {
  return WaveTexture(seed).render(w, h, A, b);
}

WarpedPatch patchAt(const cv::Mat& ref, const Vec2& px, const Eigen::Matrix2d& A) {
  WarpedPatch p;
  EXPECT_TRUE(tracking::warpPatch(ref, A, px, 0, 0, p));
  return p;
}
}  // namespace

// Features are aligned where the detector puts them: on corners, where both directions are
// constrained (elsewhere 8-bit quantisation alone moves the optimum along the weak direction).
std::vector<Vec2> cornersOf(const cv::Mat& image, size_t count) {
  // The strongest Shi-Tomasi scores at least 15 px apart (smooth waves give FAST no corners).
  std::vector<std::pair<double, Vec2>> scored;
  for (int y = 20; y < image.rows - 20; y += 2)
    for (int x = 20; x < image.cols - 20; x += 2)
      scored.push_back({image::shiTomasiScore(image, x, y), Vec2(x, y)});
  std::sort(scored.begin(), scored.end(), [](const auto& a, const auto& b) { return a.first > b.first; });
  std::vector<Vec2> px;
  for (const auto& [score, p] : scored) {
    bool far = true;
    for (const auto& q : px) far = far && (p - q).norm() >= 15;
    if (far && px.size() < count) px.push_back(p);
  }
  return px;
}

TEST(FeatureAlignment, Align2DRecoversSubPixelShifts) {
  const cv::Mat ref = smoothTexture(160, 120, 1);
  const auto corners = cornersOf(ref, 8);
  ASSERT_GE(corners.size(), 5u);
  for (const Vec2& shift : {Vec2(0.37, -0.21), Vec2(-0.73, 0.5), Vec2(2.25, 1.1)}) {
    const cv::Mat cur = warpImage(1, 160, 120, Eigen::Matrix2d::Identity(), shift);
    for (const Vec2& px : corners) {
      const WarpedPatch patch = patchAt(ref, px, Eigen::Matrix2d::Identity());
      Vec2 estimate = px + shift + Vec2(1.2, -0.9);  // start more than a pixel off
      ASSERT_TRUE(tracking::align2D(cur, patch, estimate)) << px.transpose();
      EXPECT_LT((estimate - (px + shift)).norm(), 0.05) << px.transpose();
    }
  }
}

TEST(FeatureAlignment, Align2DWithAKnownAffineWarpAndIntensityOffset) {
  const cv::Mat ref = smoothTexture(200, 150, 2);
  Eigen::Matrix2d A;
  A << 1.12, 0.08, -0.05, 0.93;  // scale, shear, a little rotation
  const Vec2 b(4.3, -2.6);
  cv::Mat cur = warpImage(2, 200, 150, A, b);
  cur += cv::Scalar(9);  // the current exposure is brighter
  const Vec2 px(95.3, 70.8);
  const WarpedPatch patch = patchAt(ref, px, A);
  const Vec2 truth = A * px + b;
  Vec2 estimate = truth + Vec2(0.8, 0.7);
  ASSERT_TRUE(tracking::align2D(cur, patch, estimate));
  EXPECT_LT((estimate - truth).norm(), 0.05) << (estimate - truth).transpose();
}

TEST(FeatureAlignment, Align1DMovesOnlyAlongTheDirection) {
  const cv::Mat ref = smoothTexture(160, 120, 3);
  const Vec2 dir = Vec2(0.6, 0.8);
  const Vec2 shift = 0.43 * dir;
  const cv::Mat cur = warpImage(3, 160, 120, Eigen::Matrix2d::Identity(), shift);
  const Vec2 px(80, 60);
  const WarpedPatch patch = patchAt(ref, px, Eigen::Matrix2d::Identity());
  Vec2 estimate = px + shift + 1.5 * dir;
  ASSERT_TRUE(tracking::align1D(cur, patch, dir, estimate));
  EXPECT_LT((estimate - (px + shift)).norm(), 0.05);
  // Started off the line, it stays off by the same perpendicular amount.
  const Vec2 normal(-dir.y(), dir.x());
  const Vec2 start = px + shift + 0.3 * normal + 1.0 * dir;
  Vec2 off = start;
  // It must converge (a failed alignment leaves the estimate where it started, which would
  // pass the perpendicular check for nothing) and come back along the line.
  ASSERT_TRUE(tracking::align1D(cur, patch, dir, off));
  EXPECT_NEAR((off - (px + shift)).dot(normal), 0.3, 1e-9);
  EXPECT_LT(std::abs((off - (px + shift)).dot(dir)), 0.3) << "moved from 1 px along the line to near the truth";
}

TEST(FeatureAlignment, HalvingAReversingStepEndsTheTwoCycleOfAnOvershootingPatch) {
  // The image has 2.2 times the patch's contrast, so the inverse-compositional step (from the
  // patch's gradient) overshoots: near the optimum the error goes d -> (1 - 2.2) d. The texture
  // is even about the true position (the 8x8 patch's pixels lie at -4..3 around it, so its
  // centre of symmetry is at -0.5), hence the optimum stays exactly there.
  const Vec2 truth(40.3, 30.6);
  const double w = 2 * M_PI / 12;  // wavelength 12 px
  const auto wave = [&](double dx, double dy, double amplitude) {
    return 128 + amplitude * std::cos(w * (dx + 0.5)) * std::cos(w * (dy + 0.5));
  };
  cv::Mat image(64, 80, CV_8UC1);
  for (int y = 0; y < image.rows; ++y)
    for (int x = 0; x < image.cols; ++x)
      image.at<uchar>(y, x) = cv::saturate_cast<uchar>(wave(x - truth.x(), y - truth.y(), 2.2 * 40));
  WarpedPatch patch;
  for (int y = -1; y <= tracking::kAlignPatchSize; ++y)
    for (int x = -1; x <= tracking::kAlignPatchSize; ++x)
      patch.bordered[(y + 1) * tracking::kAlignBorderedSize + (x + 1)] =
          float(wave(x - tracking::kAlignPatchHalf, y - tracking::kAlignPatchHalf, 40));
  tracking::AlignmentOptions options{30, 0.03};
  Vec2 undamped = truth + Vec2(0.4, -0.3);
  EXPECT_FALSE(tracking::align2D(image, patch, undamped, options)) << "rpg_svo's iteration cycles";
  options.halve_reversing_steps = true;
  Vec2 damped = truth + Vec2(0.4, -0.3);
  ASSERT_TRUE(tracking::align2D(image, patch, damped, options));
  EXPECT_LT((damped - truth).norm(), 0.05);
}

TEST(FeatureAlignment, APatchWithoutTextureInSomeDirectionIsNotAMatch) {
  // A vertical ramp edge (intensity by x only) fixes u but not v; a flat patch fixes neither.
  // align2D refuses both, as rpg_svo's non-finite inverse of the singular H does, instead of
  // reporting convergence wherever it started; along the edge's normal align1D still aligns.
  cv::Mat edge(64, 80, CV_8UC1);
  for (int y = 0; y < edge.rows; ++y)
    for (int x = 0; x < edge.cols; ++x)
      edge.at<uchar>(y, x) = cv::saturate_cast<uchar>(128 + 100 * std::tanh((x - 40.3) / 3.0));
  const WarpedPatch edge_patch = patchAt(edge, Vec2(40.3, 30), Eigen::Matrix2d::Identity());
  Vec2 start(40.8, 31.0);
  EXPECT_FALSE(tracking::align2D(edge, edge_patch, start));
  ASSERT_TRUE(tracking::align1D(edge, edge_patch, Vec2(1, 0), start));
  EXPECT_NEAR(start.x(), 40.3, 0.05);
  const cv::Mat flat(64, 80, CV_8UC1, cv::Scalar(90));
  const WarpedPatch flat_patch = patchAt(flat, Vec2(40, 30), Eigen::Matrix2d::Identity());
  Vec2 anywhere(41.2, 29.5);
  EXPECT_FALSE(tracking::align2D(flat, flat_patch, anywhere));
}

TEST(FeatureAlignment, FailsOutsideTheImage) {
  const cv::Mat ref = smoothTexture(100, 80, 4);
  const WarpedPatch patch = patchAt(ref, Vec2(50, 40), Eigen::Matrix2d::Identity());
  Vec2 near_border(2.0, 40.0);
  EXPECT_FALSE(tracking::align2D(ref, patch, near_border));
  Vec2 outside(-30.0, 200.0);
  EXPECT_FALSE(tracking::align2D(ref, patch, outside));
  WarpedPatch unused;
  EXPECT_FALSE(tracking::warpPatch(ref, Eigen::Matrix2d::Identity(), Vec2(1, 1), 0, 0, unused));
}

TEST(AffineWarp, ForwardMotionTowardsAPlaneScalesThePatch) {
  const geometry::PinholeCamera cam(640, 480, 500, 500, 320, 240);
  const Vec2 px(400, 300);
  const geometry::Vec3 f = cam.unproject(px);
  const double z = 10.0;
  // 1 m forward towards a fronto-parallel plane at 10 m: everything scales by 10 / 9.
  const geometry::SE3 T_cur_ref(geometry::SO3(), geometry::Vec3(0, 0, -1));
  const Eigen::Matrix2d A = tracking::affineWarp(cam, cam, px, f, z / f.z(), T_cur_ref, 0);
  EXPECT_NEAR(A(0, 0), 10.0 / 9.0, 1e-9);
  EXPECT_NEAR(A(1, 1), 10.0 / 9.0, 1e-9);
  EXPECT_NEAR(A(0, 1), 0.0, 1e-9);
  EXPECT_NEAR(A(1, 0), 0.0, 1e-9);
}

TEST(AffineWarp, SearchLevelFollowsTheWarpArea) {
  const Eigen::Matrix2d I = Eigen::Matrix2d::Identity();
  EXPECT_EQ(tracking::bestSearchLevel(I, 0, 4), 0);
  EXPECT_EQ(tracking::bestSearchLevel(2.0 * I, 0, 4), 1);   // area 4
  EXPECT_EQ(tracking::bestSearchLevel(4.0 * I, 0, 4), 2);   // 16 -> 4 -> 1
  EXPECT_EQ(tracking::bestSearchLevel(100.0 * I, 0, 3), 3); // capped
  // A patch of a level-2 feature seen at its own scale stays on level 2; seen twice as large,
  // one level coarser; seen at half the size, one level finer.
  EXPECT_EQ(tracking::bestSearchLevel(I, 2, 4), 2);
  EXPECT_EQ(tracking::bestSearchLevel(2.0 * I, 2, 4), 3);
  EXPECT_EQ(tracking::bestSearchLevel(0.5 * I, 2, 4), 1);
}

TEST(AffineWarp, WarpedPatchOnACoarserSearchLevelMatchesThatLevel) {
  // A patch seen twice as large in the current image is searched on level 1, where it has its
  // reference size again: the warped patch equals the current level-1 image around the feature.
  const cv::Mat ref = smoothTexture(200, 160, 5);
  const Eigen::Matrix2d A = 2.0 * Eigen::Matrix2d::Identity();
  const Vec2 b(-60, -50);
  const cv::Mat cur = warpImage(5, 200, 160, A, b);
  cv::Mat cur_level1;
  cv::resize(cur, cur_level1, cv::Size(), 0.5, 0.5, cv::INTER_AREA);
  const Vec2 px(70, 60);
  const int level = tracking::bestSearchLevel(A, 0, 3);
  ASSERT_EQ(level, 1);
  WarpedPatch patch;
  ASSERT_TRUE(tracking::warpPatch(ref, A, px, 0, level, patch));
  const Vec2 truth = image::levelFromBase(Vec2(A * px + b), level);
  Vec2 estimate = truth + Vec2(0.6, -0.4);
  ASSERT_TRUE(tracking::align2D(cur_level1, patch, estimate));
  EXPECT_LT((estimate - truth).norm(), 0.05);
}
