// Depth predictor backends that need no network: gt, files and the simulated CNN, whose
// measured error statistics must match its configuration.
#include <gtest/gtest.h>

#include <cmath>
#include <functional>
#include <iostream>
#include <opencv2/imgproc.hpp>

#include "cnnsvo/depth/network_depth_predictor.hpp"
#include "cnnsvo/depth/simulated_depth.hpp"
#include "cnnsvo/error.hpp"
#include "input_error.hpp"

using namespace cnnsvo;
using depth::SimulatedDepthOptions;
using depth::SimulatedDepthPredictor;

namespace {
const geometry::PinholeCamera kCamera(320, 96, 300, 300, 160, 48);

// A street-like ground truth: a road plane below the horizon (depth growing towards it),
// a facade at 12 m on the left, a box at 6 m, sky (+inf) above.
cv::Mat streetDepth() {
  cv::Mat d(kCamera.height(), kCamera.width(), CV_32FC1);
  for (int y = 0; y < d.rows; ++y)
    for (int x = 0; x < d.cols; ++x) {
      float v = std::numeric_limits<float>::infinity();
      if (y > 50) v = float(1.65 * 300 / (y - 48));  // road: z = h * fy / (v - cy)
      if (x < 100) v = 12.0f;
      if (x > 200 && x < 260 && y > 30) v = 6.0f;
      d.at<float>(y, x) = v;
    }
  return d;
}

// Pixels at least `margin` px from any depth discontinuity and with finite depth.
cv::Mat interiorMask(const cv::Mat& gt, int margin) {
  cv::Mat finite = (gt == gt) & (gt < 1e6);
  cv::Mat log_gt;
  cv::log(cv::max(gt, 1e-3f), log_gt);
  log_gt.setTo(0, ~finite);
  cv::Mat gx, gy;
  cv::Sobel(log_gt, gx, CV_32F, 1, 0);
  cv::Sobel(log_gt, gy, CV_32F, 0, 1);
  cv::Mat edge = (cv::abs(gx) + cv::abs(gy)) > 0.2f;
  edge |= ~finite;
  cv::dilate(edge, edge, cv::Mat(), cv::Point(-1, -1), margin);
  return ~edge;
}

struct LogRatioStats {
  double median_ratio = 0, stddev = 0, abs_rel = 0;
};

LogRatioStats measure(const cv::Mat& sim, const cv::Mat& gt, const cv::Mat& mask) {
  std::vector<double> logs;
  double abs_rel = 0;
  for (int y = 0; y < gt.rows; ++y)
    for (int x = 0; x < gt.cols; ++x)
      if (mask.at<uchar>(y, x)) {
        logs.push_back(std::log(sim.at<float>(y, x) / gt.at<float>(y, x)));
        abs_rel += std::abs(sim.at<float>(y, x) - gt.at<float>(y, x)) / gt.at<float>(y, x);
      }
  LogRatioStats s;
  double mean = 0;
  for (double v : logs) mean += v;
  mean /= double(logs.size());
  for (double v : logs) s.stddev += (v - mean) * (v - mean);
  s.stddev = std::sqrt(s.stddev / double(logs.size()));
  std::nth_element(logs.begin(), logs.begin() + long(logs.size() / 2), logs.end());
  s.median_ratio = std::exp(logs[logs.size() / 2]);
  s.abs_rel = abs_rel / double(logs.size());
  return s;
}

depth::FrameContext contextWith(const cv::Mat& gt, int index = 0) {
  depth::FrameContext f;
  f.frame_index = index;
  f.ground_truth_depth = gt;
  f.source = "test";
  return f;
}
}  // namespace

TEST(SimulatedDepth, ScaleAndSpreadMatchTheConfiguration) {
  const cv::Mat gt = streetDepth();
  const cv::Mat mask = interiorMask(gt, 4);
  SimulatedDepthOptions o;
  o.scale = 1.1;
  o.lowfreq_sigma = 0.08;
  o.noise_sigma = 0.04;
  // Averaged over frames: each frame's field is one smooth draw, its spread is exact per frame.
  double median = 0, stddev = 0;
  const int frames = 8;
  for (int f = 0; f < frames; ++f) {
    const auto s = measure(SimulatedDepthPredictor(o).degrade(gt, f), gt, mask);
    median += s.median_ratio / frames;
    stddev += s.stddev / frames;
  }
  std::cout << "measured median ratio " << median << ", log-ratio std " << stddev << '\n';
  EXPECT_NEAR(median, 1.1, 0.02);
  EXPECT_NEAR(stddev, std::hypot(0.08, 0.04), 0.015);
}

TEST(SimulatedDepth, DefaultsGiveAboutTenPercentError) {
  const cv::Mat gt = streetDepth();
  const auto s = measure(SimulatedDepthPredictor().degrade(gt, 3), gt, interiorMask(gt, 4));
  std::cout << "defaults: mean absolute relative error " << s.abs_rel << '\n';
  EXPECT_GT(s.abs_rel, 0.07);
  EXPECT_LT(s.abs_rel, 0.13);
}

TEST(SimulatedDepth, LowFrequencyErrorIsSmoothNoiseIsNot) {
  const cv::Mat gt = cv::Mat(kCamera.height(), kCamera.width(), CV_32FC1, cv::Scalar(10.0f));
  SimulatedDepthOptions smooth;
  smooth.noise_sigma = 0;
  smooth.edge_blur_px = 0;
  smooth.lowfreq_sigma = 0.1;
  const cv::Mat a = SimulatedDepthPredictor(smooth).degrade(gt, 0);
  // Neighbouring pixels 3 px apart differ far less than the field's spread.
  double step = 0;
  int n = 0;
  for (int y = 0; y < a.rows; ++y)
    for (int x = 0; x + 3 < a.cols; ++x, ++n)
      step += std::abs(std::log(a.at<float>(y, x + 3) / a.at<float>(y, x)));
  EXPECT_LT(step / n, 0.1 * 0.25);
  SimulatedDepthOptions noisy = smooth;
  noisy.lowfreq_sigma = 0;
  noisy.noise_sigma = 0.05;
  const cv::Mat b = SimulatedDepthPredictor(noisy).degrade(gt, 0);
  step = 0;
  n = 0;
  for (int y = 0; y < b.rows; ++y)
    for (int x = 0; x + 1 < b.cols; ++x, ++n)
      step += std::abs(std::log(b.at<float>(y, x + 1) / b.at<float>(y, x)));
  // Independent N(0, s) pixels: E|a - b| = 2 s / sqrt(pi).
  EXPECT_NEAR(step / n, 2 * 0.05 / std::sqrt(M_PI), 0.005);
}

TEST(SimulatedDepth, TheSmoothFieldIsTheSameWhateverTheNoise) {
  // The field and the noise draw from generators of their own: the same seed and frame give the
  // same smooth error with the noise on or off, so the two can be studied apart (the ratio of
  // the two maps is the noise alone, zero-mean over any block of pixels).
  const cv::Mat gt = cv::Mat(kCamera.height(), kCamera.width(), CV_32FC1, cv::Scalar(10.0f));
  SimulatedDepthOptions quiet;
  quiet.noise_sigma = 0;
  quiet.edge_blur_px = 0;
  SimulatedDepthOptions noisy = quiet;
  noisy.noise_sigma = 0.05;
  const cv::Mat a = SimulatedDepthPredictor(quiet).degrade(gt, 4), b = SimulatedDepthPredictor(noisy).degrade(gt, 4);
  cv::Mat log_ratio;
  cv::log(b / a, log_ratio);
  const int block = 16;
  double worst = 0, spread = 0;
  int blocks = 0;
  for (int y = 0; y + block <= log_ratio.rows; y += block)
    for (int x = 0; x + block <= log_ratio.cols; x += block, ++blocks) {
      worst = std::max(worst, std::abs(cv::mean(log_ratio(cv::Rect(x, y, block, block)))[0]));
      cv::Scalar mean, stddev;
      cv::meanStdDev(log_ratio(cv::Rect(x, y, block, block)), mean, stddev);
      spread += stddev[0];
    }
  ASSERT_GT(blocks, 20);
  // Block means of 256 N(0, 0.05) draws: sigma 0.003; a field of its own would give 0.07 x 1.4.
  EXPECT_LT(worst, 0.015);
  EXPECT_NEAR(spread / blocks, 0.05, 0.005) << "the ratio is the noise";
}

TEST(SimulatedDepth, BlursAcrossDepthEdgesAndClampsFar) {
  cv::Mat gt(kCamera.height(), kCamera.width(), CV_32FC1, cv::Scalar(5.0f));
  gt.colRange(160, 320).setTo(200.0f);  // beyond the 80 m clamp
  gt.at<float>(10, 300) = std::numeric_limits<float>::quiet_NaN();  // no depth: "far"
  SimulatedDepthOptions o;
  o.scale = 1;
  o.lowfreq_sigma = 0;
  o.noise_sigma = 0;
  o.edge_blur_px = 2;
  const cv::Mat d = SimulatedDepthPredictor(o).degrade(gt, 0);
  EXPECT_NEAR(d.at<float>(40, 20), 5.0f, 1e-4);
  EXPECT_NEAR(d.at<float>(40, 300), 80.0f, 1e-4);
  EXPECT_NEAR(d.at<float>(10, 300), 80.0f, 1e-4);
  // Next to the edge the depth lies between the two sides (smooth like a CNN's).
  EXPECT_GT(d.at<float>(40, 159), 6.0f);
  EXPECT_LT(d.at<float>(40, 160), 79.0f);
}

TEST(SimulatedDepth, DeterministicPerSeedAndFrame) {
  const cv::Mat gt = streetDepth();
  const SimulatedDepthPredictor a, b;
  EXPECT_EQ(cv::norm(a.degrade(gt, 5), b.degrade(gt, 5), cv::NORM_INF), 0.0);
  EXPECT_GT(cv::norm(a.degrade(gt, 5), a.degrade(gt, 6), cv::NORM_INF), 0.0);
  SimulatedDepthOptions other;
  other.seed = 2;
  EXPECT_GT(cv::norm(a.degrade(gt, 5), SimulatedDepthPredictor(other).degrade(gt, 5),
                     cv::NORM_INF),
            0.0);
}

TEST(SimulatedDepth, IsLabelledAndNeedsGroundTruth) {
  SimulatedDepthPredictor p;
  EXPECT_TRUE(p.fromGroundTruth());
  EXPECT_NE(p.describe().find("simulated"), std::string::npos);
  EXPECT_NE(p.describe().find("not a network"), std::string::npos);
  try {
    p.predict(cv::Mat(), kCamera, depth::FrameContext{});
    FAIL() << "no error without ground truth";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("depth_gt"), std::string::npos) << e.what();
  }
  const cv::Mat wrong(10, 10, CV_32FC1, cv::Scalar(1.0f));
  EXPECT_THROW(p.predict(cv::Mat(), kCamera, contextWith(wrong)), InputError);
  // One column short, one row short: each dimension is checked.
  for (const cv::Size size :
       {cv::Size(kCamera.width() - 1, kCamera.height()), cv::Size(kCamera.width(), kCamera.height() - 1)}) {
    const cv::Mat off_by_one(size, CV_32FC1, cv::Scalar(1.0f));
    EXPECT_THROW(p.predict(cv::Mat(), kCamera, contextWith(off_by_one)), InputError) << size;
    EXPECT_THROW(depth::makeGroundTruthDepth()->predict(cv::Mat(), kCamera, contextWith(off_by_one)), InputError) << size;
  }
  SimulatedDepthOptions bad;
  bad.scale = -1;
  EXPECT_THROW(SimulatedDepthPredictor{bad}, InputError);
  // The options' bounds at their edges: a 2 px field cell is the finest, min < max depth.
  SimulatedDepthOptions edge;
  edge.lowfreq_cell_px = 2;
  EXPECT_NO_THROW(SimulatedDepthPredictor{edge});
  edge.lowfreq_cell_px = 1;
  EXPECT_THROW(SimulatedDepthPredictor{edge}, InputError);
  SimulatedDepthOptions range;
  range.max_depth = range.min_depth;
  EXPECT_THROW(SimulatedDepthPredictor{range}, InputError);
}

TEST(GroundTruthDepth, ReturnsTheMapAsIsAndIsLabelled) {
  const cv::Mat gt = streetDepth();
  auto p = depth::makeGroundTruthDepth();
  EXPECT_TRUE(p->fromGroundTruth());
  const cv::Mat d = p->predict(cv::Mat(), kCamera, contextWith(gt));
  EXPECT_EQ(cv::norm(d, gt, cv::NORM_INF), 0.0);
}

TEST(FileDepth, ReturnsTheFileMapAndNamesTheFolderWhenMissing) {
  auto p = depth::makeFileDepth();
  EXPECT_FALSE(p->fromGroundTruth());
  depth::FrameContext f;
  f.frame_index = 7;
  f.source = "seq";
  try {
    p->predict(cv::Mat(), kCamera, f);
    FAIL() << "no error";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("frame 7"), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find("SEQ/depth"), std::string::npos) << e.what();
  }
  f.file_depth = streetDepth();
  EXPECT_EQ(cv::norm(p->predict(cv::Mat(), kCamera, f), f.file_depth, cv::NORM_INF), 0.0);
}

TEST(DepthPriorSources, AMapWithoutOnePositiveDepthIsAnErrorNamingTheFrame) {
  // All missing (NaN), all zero or negative: none could seed a point, so no run could start.
  cv::Mat none(kCamera.height(), kCamera.width(), CV_32FC1,
               cv::Scalar(std::numeric_limits<float>::quiet_NaN()));
  none.at<float>(0, 0) = 0.0f;
  none.at<float>(0, 1) = -3.0f;
  const cv::Mat one_valid = [&] {
    cv::Mat m = none.clone();
    m.at<float>(5, 5) = 12.0f;
    return m;
  }();
  depth::FrameContext gt = contextWith(none, 4);
  gt.source = "seq/image_0/000004.png";
  const auto expectErrorNamingTheFrame = [&](depth::DepthPredictor& p) {
    const std::string msg = test::inputErrorOf([&] { p.predict(cv::Mat(), kCamera, gt); });
    EXPECT_NE(msg.find("000004.png"), std::string::npos) << msg;
    EXPECT_NE(msg.find("frame 4"), std::string::npos) << msg;
    EXPECT_NE(msg.find("positive depth"), std::string::npos) << msg;
  };
  SimulatedDepthPredictor simulated;
  expectErrorNamingTheFrame(simulated);
  expectErrorNamingTheFrame(*depth::makeGroundTruthDepth());
  EXPECT_NO_THROW(
      depth::makeGroundTruthDepth()->predict(cv::Mat(), kCamera, contextWith(one_valid)));

  auto files = depth::makeFileDepth();
  depth::FrameContext f;
  f.file_depth = none;
  EXPECT_THROW(files->predict(cv::Mat(), kCamera, f), InputError);
  f.file_depth = one_valid;
  EXPECT_EQ(cv::countNonZero(files->predict(cv::Mat(), kCamera, f) > 0), 1);
}

TEST(DepthBackend, NamesRoundTrip) {
  for (const char* n : {"vulkan", "cpu", "files", "simulated", "gt"})
    EXPECT_EQ(depth::backendName(depth::parseDepthBackend(n)), n);
  EXPECT_THROW(depth::parseDepthBackend("tensorrt"), InputError);
}

// ---- the network adaptor, with stand-in networks of known behaviour ----

namespace {
// Returns a fixed disparity map (a function of the column) and records the input it got.
class StandInNetwork : public depth::DisparityNetwork {
 public:
  StandInNetwork(int w, int h, std::function<float(int x, int y, const std::vector<float>&)> f)
      : w_(w), h_(h), f_(std::move(f)) {}
  std::string describe() const override { return "stand-in"; }
  int inputWidth() const override { return w_; }
  int inputHeight() const override { return h_; }
  std::vector<float> disparity(const std::vector<float>& rgb) override {
    inputs.push_back(rgb);
    std::vector<float> d(size_t(w_) * h_);
    for (int y = 0; y < h_; ++y)
      for (int x = 0; x < w_; ++x) d[size_t(y) * w_ + x] = f_(x, y, rgb);
    return d;
  }
  std::vector<std::vector<float>> inputs;

 private:
  int w_, h_;
  std::function<float(int, int, const std::vector<float>&)> f_;
};
}  // namespace

TEST(NetworkDepthPredictor, KnownDisparityGivesKnownDepthAtCameraSize) {
  auto net = std::make_unique<StandInNetwork>(512, 256, [](int, int, const auto&) { return 0.01f; });
  depth::NetworkDepthPredictor p(std::move(net), {});
  const geometry::PinholeCamera kitti(1241, 376, 718.856, 718.856, 607.19, 185.22);
  const cv::Mat image(376, 1241, CV_8UC3, cv::Scalar(10, 20, 30));
  const cv::Mat d = p.predict(image, kitti, {});
  ASSERT_EQ(d.size(), cv::Size(1241, 376));
  EXPECT_NEAR(d.at<float>(0, 0), 0.54 * 718.856 / (1241 * 0.01), 1e-3);  // 31.28 m
  EXPECT_NEAR(d.at<float>(375, 1240), 31.28, 0.01);
  // The same camera at half the resolution: the same depth (the network sees both at 512 px).
  const geometry::PinholeCamera half(620, 188, 718.856 * 620 / 1241, 718.856 * 188 / 376, 303.6, 92.6);
  EXPECT_NEAR(p.predict(cv::Mat(188, 620, CV_8UC1, cv::Scalar(0)), half, {}).at<float>(50, 50), 31.28, 0.01);
  // A longer lens (the focal length of the full-size image on the half-size one): paper eq. 6,
  // applied once, twice the depth.
  const geometry::PinholeCamera longer(620, 188, 718.856, 718.856, 310, 94);
  auto net2 = std::make_unique<StandInNetwork>(512, 256, [](int, int, const auto&) { return 0.01f; });
  depth::NetworkDepthPredictor p2(std::move(net2), {});
  EXPECT_NEAR(p2.predict(cv::Mat(188, 620, CV_8UC1, cv::Scalar(0)), longer, {}).at<float>(50, 50),
              0.54 * 718.856 / (620 * 0.01), 0.02);  // 62.6 m
}

TEST(NetworkDepthPredictor, ANonFiniteDisparityFailsThePredictionInsteadOfBecomingDepth) {
  // One NaN (a shader that wrote nothing there, a broken device) in an otherwise good map.
  auto net = std::make_unique<StandInNetwork>(128, 64, [](int x, int y, const auto&) {
    return x == 5 && y == 7 ? std::numeric_limits<float>::quiet_NaN() : 0.05f;
  });
  depth::NetworkDepthPredictor p(std::move(net), {});
  const cv::Mat image(64, 128, CV_8UC1, cv::Scalar(100));
  try {
    p.predict(image, kCamera, {});
    FAIL() << "a NaN disparity was accepted";
  } catch (const std::runtime_error& e) {
    EXPECT_NE(std::string(e.what()).find("1 non-finite disparities of 8192"), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find("stand-in"), std::string::npos) << e.what();
  }
}

TEST(NetworkDepthPredictor, InputIsRgbInUnitRangeAtNetworkSize) {
  auto owned = std::make_unique<StandInNetwork>(128, 64, [](int, int, const auto&) { return 0.1f; });
  StandInNetwork* net = owned.get();
  depth::NetworkDepthPredictor p(std::move(owned), {});
  const cv::Mat blue(100, 300, CV_8UC3, cv::Scalar(255, 0, 51));  // BGR: B = 255, R = 51
  p.predict(blue, geometry::PinholeCamera(300, 100, 200, 200, 150, 50), {});
  ASSERT_EQ(net->inputs.size(), 1u);
  const auto& in = net->inputs[0];
  ASSERT_EQ(in.size(), 3u * 128 * 64);
  EXPECT_NEAR(in[0], 0.2f, 1e-6);                 // R plane first
  EXPECT_NEAR(in[128 * 64], 0.0f, 1e-6);          // G
  EXPECT_NEAR(in[2 * 128 * 64 + 77], 1.0f, 1e-6); // B
  // A grey image becomes three equal planes.
  p.predict(cv::Mat(10, 10, CV_8UC1, cv::Scalar(128)), geometry::PinholeCamera(10, 10, 9, 9, 5, 5),
            {});
  ASSERT_EQ(net->inputs.size(), 2u);
  EXPECT_NEAR(net->inputs[1][5], 128 / 255.0f, 1e-6);
  EXPECT_NEAR(net->inputs[1][2 * 128 * 64 + 5], 128 / 255.0f, 1e-6);
  // Other image types are refused with the field named.
  EXPECT_THROW(p.predict(cv::Mat(10, 10, CV_32FC1, cv::Scalar(0)),
                         geometry::PinholeCamera(10, 10, 9, 9, 5, 5), {}),
               InputError);
}

TEST(NetworkDepthPredictor, FlipPostProcessingBlendsAsMonodepth) {
  // The stand-in answers with the column position x / (w - 1) whatever it sees: for the
  // mirrored image that is mirrored back to 1 - x / (w - 1). monodepth's blend then uses the
  // mirrored prediction at the left border, the direct one at the right, the mean inside.
  const int w = 101, h = 4;
  const cv::Mat d0(h, w, CV_32FC1), d1m(h, w, CV_32FC1);
  for (int x = 0; x < w; ++x) {
    d0.col(x).setTo(float(x) / (w - 1));
    d1m.col(x).setTo(float(x) / (w - 1));  // as returned for the mirrored input
  }
  const cv::Mat out = depth::postProcessDisparity(d0, d1m);
  EXPECT_NEAR(out.at<float>(0, 0), 1.0f, 1e-6);     // l = 0: only d1 = 1 - 0
  EXPECT_NEAR(out.at<float>(0, 100), 1.0f, 1e-6);   // l = 1: only d0 = 1
  EXPECT_NEAR(out.at<float>(0, 50), 0.5f, 1e-6);    // the mean of 0.5 and 0.5
  EXPECT_NEAR(out.at<float>(0, 30), 0.5f, 1e-6);    // mean of 0.3 and 0.7
  // l = 0.075: l_mask = 0.5, so 0.5 d1 + 0.5 m with d1 = 0.925, m = 0.5.
  const cv::Mat d0b(h, 201, CV_32FC1), d1b(h, 201, CV_32FC1);
  for (int x = 0; x < 201; ++x) {
    d0b.col(x).setTo(float(x) / 200);
    d1b.col(x).setTo(float(x) / 200);
  }
  EXPECT_NEAR(depth::postProcessDisparity(d0b, d1b).at<float>(1, 15), 0.5 * 0.925 + 0.5 * 0.5,
              1e-6);
}

TEST(NetworkDepthPredictor, FlipRunsTheMirroredImage) {
  // A network whose disparity is the red channel: mirrored twice, the blend gives it back.
  auto owned = std::make_unique<StandInNetwork>(64, 64, [](int x, int y, const auto& rgb) {
    return 0.01f + 0.1f * rgb[size_t(y) * 64 + x];
  });
  StandInNetwork* net = owned.get();
  depth::NetworkPredictorOptions o;
  o.flip = true;
  depth::NetworkDepthPredictor p(std::move(owned), o);
  cv::Mat image(64, 64, CV_8UC3);
  for (int y = 0; y < 64; ++y)
    for (int x = 0; x < 64; ++x) image.at<cv::Vec3b>(y, x) = cv::Vec3b(0, 0, uchar(4 * x));
  p.predict(image, geometry::PinholeCamera(64, 64, 50, 50, 32, 32), {});
  EXPECT_EQ(net->inputs.size(), 2u);
  const cv::Mat& disp = p.lastDisparity();
  for (int x : {0, 5, 31, 60, 63})
    EXPECT_NEAR(disp.at<float>(10, x), 0.01f + 0.1f * (4 * x) / 255.0f, 1e-5) << x;
}
