// Tracking and mapping on real images: KITTI odometry 06, frames 12 -> 13 of the left grey
// camera (1.2 m apart), their ground-truth poses, and the depth of frame 12 from its stereo pair (OpenCV's
// semi-global matcher, independent of the code under test). The rendered drives test exact
// properties; these tests check that the same code works on a real camera's images, with
// bounds set by the ground truth's own accuracy (the poses to about a centimetre, the stereo
// depth to about 0.3 px of disparity).
#include <gtest/gtest.h>

#include <filesystem>
#include <opencv2/calib3d.hpp>
#include <opencv2/imgproc.hpp>

#include "cnnsvo/depth/simulated_depth.hpp"
#include "cnnsvo/image/feature_detection.hpp"
#include "cnnsvo/io/camera_files.hpp"
#include "cnnsvo/io/image_loading.hpp"
#include "cnnsvo/io/trajectory_io.hpp"
#include "cnnsvo/mapping/depth_filter.hpp"
#include "cnnsvo/mapping/epipolar_matcher.hpp"
#include "cnnsvo/mapping/seed.hpp"
#include "cnnsvo/tracking/sparse_image_alignment.hpp"
#include "cnnsvo/tracking/tracking_only.hpp"
#include "cnnsvo/config/vo_parameters.hpp"
#include "cnnsvo/statistics.hpp"

using namespace cnnsvo;
using geometry::SE3;
using geometry::SO3;
using geometry::Vec2;
using geometry::Vec3;
namespace fs = std::filesystem;

namespace {

const std::string kDataDir = CNNSVO_DATA_DIR;
constexpr double kStereoBaselineM = 0.5372;  // KITTI 04-12: -P1(0,3) / P1(0,0) = 379.81 / 707.09

struct KittiFrames {
  std::shared_ptr<geometry::PinholeCamera> camera;
  std::vector<std::shared_ptr<map::Frame>> frames;  // 12 and 13 with their true poses
  cv::Mat stereo_depth;                             // z-depth of frame 12, NaN where unknown
};

// z-depth from the left/right pair by semi-global matching; a pixel keeps its depth only where
// the disparity is at least 4 px (under 95 m) and varies by under 1 px over its 5x5
// neighbourhood (no single depth on a depth edge).
cv::Mat stereoDepth(const cv::Mat& left, const cv::Mat& right, double fx) {
  const auto sgbm = cv::StereoSGBM::create(0, 128, 5, 8 * 25, 32 * 25, 1, 0, 10, 100, 1,
                                           cv::StereoSGBM::MODE_SGBM);
  cv::Mat disparity16;
  sgbm->compute(left, right, disparity16);
  cv::Mat disparity;
  disparity16.convertTo(disparity, CV_32F, 1.0 / 16);
  cv::Mat lo, hi;
  const cv::Mat box = cv::getStructuringElement(cv::MORPH_RECT, cv::Size(5, 5));
  cv::erode(disparity, lo, box);
  cv::dilate(disparity, hi, box);
  cv::Mat depth(left.size(), CV_32F, cv::Scalar(std::numeric_limits<float>::quiet_NaN()));
  for (int v = 0; v < depth.rows; ++v)
    for (int u = 0; u < depth.cols; ++u) {
      const float d = disparity.at<float>(v, u);
      if (d >= 4 && hi.at<float>(v, u) - lo.at<float>(v, u) < 1.0f && lo.at<float>(v, u) > 0)
        depth.at<float>(v, u) = float(fx * kStereoBaselineM / d);
    }
  return depth;
}

std::optional<KittiFrames> loadKittiFrames() {
  const std::string images = kDataDir + "/images/", yaml = kDataDir + "/calib/camera_kitti04-12.yaml",
                    gt = kDataDir + "/kitti_gt/06.txt";
  for (const std::string& f : {images + "kitti06-12.png", images + "kitti06-12-R.png",
                               images + "kitti06-13.png", yaml, gt})
    if (!fs::exists(f)) return std::nullopt;
  KittiFrames k;
  k.camera = std::make_shared<geometry::PinholeCamera>(io::loadCameraYaml(yaml));
  const io::Trajectory poses = io::readTrajectory(gt);
  const auto grey = [&](const std::string& name) {
    return io::fitImageToCamera(io::readImage(images + name, false), *k.camera, images + name);
  };
  const std::vector<std::string> names{"kitti06-12.png", "kitti06-13.png"};
  for (int i = 0; i < 2; ++i) {
    auto f = std::make_shared<map::Frame>(12 + i, 0.1 * i, k.camera, grey(names[size_t(i)]), 5);
    f->setPose(poses.poses[size_t(12 + i)].inverse());
    k.frames.push_back(f);
  }
  k.stereo_depth = stereoDepth(k.frames[0]->image(0), grey("kitti06-12-R.png"), k.camera->fx());
  return k;
}

// The stereo depth with its holes filled: an unknown pixel takes the nearest known depth of its
// row (rows without any stay unknown). A crude dense map, as a network's would be.
cv::Mat filledDepth(const cv::Mat& stereo_depth) {
  cv::Mat dense = stereo_depth.clone();
  for (int v = 0; v < dense.rows; ++v) {
    float* row = dense.ptr<float>(v);
    std::vector<int> known;
    for (int u = 0; u < dense.cols; ++u)
      if (std::isfinite(row[u])) known.push_back(u);
    if (known.empty()) continue;
    size_t k = 0;
    for (int u = 0; u < dense.cols; ++u) {
      while (k + 1 < known.size() && std::abs(known[k + 1] - u) <= std::abs(known[k] - u)) ++k;
      row[u] = stereo_depth.at<float>(v, known[k]);
    }
  }
  return dense;
}

// The simulated network's depth map from the stereo depth, filled first so that the simulated
// edge blur does not mix in far values where the stereo matcher left holes.
cv::Mat simulatedCnnDepth(const cv::Mat& stereo_depth) {
  return depth::SimulatedDepthPredictor().degrade(filledDepth(stereo_depth), 12);
}

// Depth along the bearing of a pixel from the stereo map; empty where it has none.
std::optional<double> stereoDepthAlongBearing(const KittiFrames& k, const Vec2& px) {
  const float z = k.stereo_depth.at<float>(int(std::lround(px.y())), int(std::lround(px.x())));
  if (!std::isfinite(z)) return std::nullopt;
  return double(z) / k.camera->unproject(px).z();
}

class RealKitti : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    auto loaded = loadKittiFrames();
    if (loaded) kitti_ = new KittiFrames(std::move(*loaded));
  }
  static void TearDownTestSuite() { delete kitti_; }
  void SetUp() override {
    if (!kitti_) GTEST_SKIP() << "reference data not found at " << kDataDir;
  }
  static KittiFrames* kitti_;
};
KittiFrames* RealKitti::kitti_ = nullptr;

}  // namespace

TEST_F(RealKitti, StereoDepthCoversTheFeatures) {
  // The fixture itself: most corners of frame 12 get a stereo depth, and the depths are those
  // of a street (a few metres to tens of metres).
  const auto& kf = *kitti_->frames[0];
  image::DetectorOptions d;
  const image::FeatureGrid grid(kf.camera().width(), kf.camera().height(), d.cell_size);
  int corners = 0, with_depth = 0;
  std::vector<double> depths;
  for (const auto& c : image::detectFeatures(kf.pyramid(), d, grid)) {
    ++corners;
    if (const auto z = stereoDepthAlongBearing(*kitti_, c.px)) {
      ++with_depth;
      depths.push_back(*z);
    }
  }
  std::cout << corners << " corners, " << with_depth << " with stereo depth, median "
            << median(depths) << " m\n";
  EXPECT_GT(corners, 100);
  EXPECT_GT(with_depth, corners / 2);
  EXPECT_GT(median(depths), 4.0);
  EXPECT_LT(median(depths), 40.0);
}

TEST_F(RealKitti, TheEpipolarMatcherFindsTheStereoDepthWithTheCnnPriorAndSearchesLessThanSvo) {
  const auto& kf = *kitti_->frames[0];
  const auto& cur = *kitti_->frames[1];
  // The network stands in as the same simulated degradation the rendered tests use, applied
  // to the stereo depth.
  const cv::Mat cnn = simulatedCnnDepth(kitti_->stereo_depth);
  image::DetectorOptions d;
  const image::FeatureGrid grid(kf.camera().width(), kf.camera().height(), d.cell_size);
  std::vector<double> depths;
  for (int v = 0; v < kitti_->stereo_depth.rows; v += 4)
    for (int u = 0; u < kitti_->stereo_depth.cols; u += 4)
      if (std::isfinite(kitti_->stereo_depth.at<float>(v, u))) depths.push_back(kitti_->stereo_depth.at<float>(v, u));
  const double d_min = 0.5 * *std::min_element(depths.begin(), depths.end()), d_median = median(depths);
  int tried = 0, cnn_true = 0, cnn_wrong = 0, svo_true = 0, svo_wrong = 0;
  int tried_inside = 0, cnn_true_inside = 0;  // seeds whose stereo depth is inside the CNN interval
  double cnn_steps = 0, svo_steps = 0;
  for (const auto& c : image::detectFeatures(kf.pyramid(), d, grid)) {
    const auto truth = stereoDepthAlongBearing(*kitti_, c.px);
    if (!truth) continue;
    const Vec3 f = kf.camera().unproject(c.px);
    const Vec2 px_true = cur.camera().project(cur.T_cam_world() * (kf.T_world_cam() * (f * *truth)));
    if (!cur.camera().isInFrame(px_true, 10)) continue;
    ++tried;
    const double d_cnn = cnn.at<float>(int(c.px.y()), int(c.px.x())) / f.z();
    const auto search = [&](const mapping::SeedPrior& p) {
      mapping::Seed s;
      s.mu = p.mu;
      s.sigma2 = p.sigma2;
      return mapping::findEpipolarMatchDirect(kf, cur, c.px, f, c.level, 1 / p.mu, s.searchMinDepth(),
                                              s.searchMaxDepth()).match;
    };
    // A match is true when it lands within two pixels of the ground truth's projection (the
    // poses' and the stereo depth's errors are about a pixel here) or within its search level's pixel.
    const auto judge = [&](const std::optional<mapping::EpipolarMatch>& m, int& good, int& bad, double& steps) {
      if (!m) return;
      steps += m->steps;
      ((m->px_cur - px_true).norm() < std::max(2.0, double(1 << m->search_level)) ? good : bad)++;
    };
    const mapping::SeedPrior cnn_prior = mapping::cnnPrior(d_cnn, d_min);
    mapping::Seed interval;
    interval.mu = cnn_prior.mu;
    interval.sigma2 = cnn_prior.sigma2;
    const bool inside = *truth >= interval.searchMinDepth() && *truth <= interval.searchMaxDepth();
    tried_inside += inside;
    const int before = cnn_true;
    judge(search(cnn_prior), cnn_true, cnn_wrong, cnn_steps);
    cnn_true_inside += inside && cnn_true > before;
    judge(search(mapping::svoPrior(d_median, d_min)), svo_true, svo_wrong, svo_steps);
  }
  std::cout << tried << " seeds: CNN prior " << cnn_true << " true, " << cnn_wrong << " wrong, "
            << cnn_steps / std::max(1, cnn_true + cnn_wrong) << " steps (" << cnn_true_inside << " true of "
            << tried_inside << " with the stereo depth inside its interval); SVO prior " << svo_true
            << " true, " << svo_wrong << " wrong, " << svo_steps / std::max(1, svo_true + svo_wrong)
            << " steps\n";
  // Measured: 104 seeds; CNN prior 84 true, 2 wrong, 3.1 steps (69 true of the 79 whose stereo
  // depth is inside the interval); SVO prior 94 true, 4 wrong, 31 steps. The simulated network is 20-30 % off on the right of this frame,
  // beyond the interval's +-1 sigma, so those seeds are missed by design; the SVO prior's long
  // search finds them.
  ASSERT_GT(tried, 50);
  EXPECT_GE(cnn_true_inside, 0.75 * tried_inside);
  EXPECT_GE(cnn_true, 0.7 * tried);
  EXPECT_LE(cnn_wrong, 0.05 * tried);
  EXPECT_LE(cnn_wrong, svo_wrong) << "the wide prior matches at least as many wrong patches";
  EXPECT_GT(svo_steps / std::max(1, svo_true + svo_wrong), 3 * cnn_steps / std::max(1, cnn_true + cnn_wrong))
      << "the SVO prior searches a longer segment";
}

TEST_F(RealKitti, SparseAlignmentRecoversTheGroundTruthMotionFromAPerturbedStart) {
  // Frame 12's corners with points from the stereo depth; frame 13 aligned from the true
  // motion perturbed by 5 cm and 1 degree.
  auto ref = std::make_unique<map::Frame>(0, 0.0, kitti_->camera, kitti_->frames[0]->image(0), 5);
  ref->setPose(kitti_->frames[0]->T_cam_world());
  image::DetectorOptions d;
  const image::FeatureGrid grid(ref->camera().width(), ref->camera().height(), d.cell_size);
  int id = 0;
  for (const auto& c : image::detectFeatures(ref->pyramid(), d, grid)) {
    const auto z = stereoDepthAlongBearing(*kitti_, c.px);
    if (!z) continue;
    map::Feature& f = ref->addFeature(c.px, c.level, c.score);
    auto point = std::make_shared<map::MapPoint>();
    point->id = id++;
    point->position_world = ref->T_world_cam() * (f.bearing * *z);
    f.point = point;
  }
  const auto& cur = *kitti_->frames[1];
  const SE3 T_true = cur.T_cam_world() * ref->T_world_cam();
  const SE3 perturbation(SO3::exp(Vec3(0.3, -0.8, 0.5).normalized() * (1.0 * M_PI / 180.0)),
                         Vec3(0.6, 0.2, -0.77).normalized() * 0.05);
  tracking::SparseAlignmentOptions o;
  o.max_iterations = 30;
  const auto result = tracking::SparseImageAligner(o).align(*ref, cur, perturbation * T_true);
  const SE3 error = result.T_cur_ref.inverse() * T_true;
  std::cout << result.features_used << " features, error " << 1000 * error.translation().norm()
            << " mm, " << error.rotation().angle() * 180 / M_PI << " deg (motion "
            << T_true.translation().norm() << " m)\n";
  // Measured 115 features, 13.4 mm and 0.026 deg from the ground truth (itself good to about
  // a centimetre between frames).
  EXPECT_GT(result.features_used, 80);
  EXPECT_LT(error.translation().norm(), 0.025);
  EXPECT_LT(error.rotation().angle() * 180 / M_PI, 0.1);
}

TEST_F(RealKitti, CnnSeedsConvergeToTheStereoDepthInOneUpdate) {
  // Seeds on frame 12 with the simulated network's prior, updated by frame 13.
  mapping::DepthFilterOptions o;
  o.prior = mapping::PriorKind::Cnn;
  mapping::DepthFilter filter(o);
  map::Map map;
  map.addKeyframe(kitti_->frames[0]);
  const cv::Mat cnn = simulatedCnnDepth(kitti_->stereo_depth);
  std::vector<double> depths;
  for (int v = 0; v < kitti_->stereo_depth.rows; v += 4)
    for (int u = 0; u < kitti_->stereo_depth.cols; u += 4)
      if (std::isfinite(kitti_->stereo_depth.at<float>(v, u))) depths.push_back(kitti_->stereo_depth.at<float>(v, u));
  const double d_min = *std::min_element(depths.begin(), depths.end());
  const int seeds = filter.addKeyframe(kitti_->frames[0], median(depths), 0.5 * d_min, cnn);
  const auto stats = filter.updateSeeds(*kitti_->frames[1], map);
  std::vector<double> fused_error, prior_error;
  for (const auto& c : stats.promoted) {
    const auto truth = stereoDepthAlongBearing(*kitti_, c.seed.px);
    if (!truth) continue;
    fused_error.push_back(std::abs(1.0 / c.seed.mu - *truth) / *truth);
    const double d_cnn = cnn.at<float>(int(c.seed.px.y()), int(c.seed.px.x())) / c.seed.bearing.z();
    prior_error.push_back(std::abs(d_cnn - *truth) / *truth);
  }
  int wrong = 0;
  for (double e : fused_error) wrong += e > 0.05;
  std::cout << seeds << " seeds, " << fused_error.size() << " converged with a stereo depth; median error "
            << 100 * median(fused_error) << " % (prior " << 100 * median(prior_error) << " %), "
            << wrong << " over 5 %\n";
  // Measured: 86 converged, median error 3.6 % against the prior's 10.1 %, 30 over 5 % (the
  // stereo depth itself is uncertain by 2-4 % beyond 30 m, and most seeds converge at their first
  // match, as analysed for the rendered drive in docs/BENCHMARKS.md).
  ASSERT_GT(fused_error.size(), 30u);
  EXPECT_LT(median(fused_error), 0.5 * median(prior_error)) << "the measurement improves on the prior";
  EXPECT_LT(double(wrong), 0.45 * double(fused_error.size()));
}

TEST_F(RealKitti, TheFrontEndTracksFrame13FromAFirstMapOnTheFilledStereoDepth) {
  // The frame handler as it starts a drive (CNN-SVO parameters): frame 12's features get points
  // from its depth map (the stereo depth with its holes filled, as dense as a network's), and
  // frame 13 is aligned to that first map, its features aligned and its pose optimised.
  tracking::SequenceAccess seq;
  seq.count = 2;
  const cv::Mat no_depth(kitti_->stereo_depth.size(), CV_32F, cv::Scalar(std::numeric_limits<float>::quiet_NaN()));
  seq.read = [&](int i, cv::Mat& image, cv::Mat& depth, SE3& T) {
    image = kitti_->frames[size_t(i)]->image(0);
    depth = i == 0 ? filledDepth(kitti_->stereo_depth) : no_depth;
    T = kitti_->frames[size_t(i)]->T_world_cam();
  };
  const auto run = tracking::runTrackingOnly(kitti_->camera, config::cnnSvoParameters(), seq);
  ASSERT_EQ(run.frames.size(), 2u);
  const auto& second = run.frames[1];
  std::cout << tracking::stageName(second.report.stage) << ": " << tracking::resultName(second.report.result)
            << ", " << second.report.reprojected_matches << " matches, error "
            << 1000 * second.translation_error_m << " mm, " << second.rotation_error_deg << " deg\n";
  // Measured: tracked with 91 matches, 14.3 mm and 0.027 deg from the ground truth.
  EXPECT_NE(second.report.result, tracking::FrameResult::Failure) << second.report.failure;
  EXPECT_GT(second.report.reprojected_matches, 50);
  EXPECT_LT(second.translation_error_m, 0.025);
  EXPECT_LT(second.rotation_error_deg, 0.1);
}
