// cnnsvo-depth and cnnsvo-bench-depth as a user runs them: the four output files with their
// sizes and values, the Vulkan path agreeing with --cpu, the camera option, the one-line
// errors (unreadable image, no Vulkan driver) and the benchmark's JSON. The network runs at a
// small input size (hidden --net-size) to keep the suite fast on lavapipe.
#include <gtest/gtest.h>
#include <sstream>

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <string>
#include <utility>
#include <vector>
#include <nlohmann/json.hpp>
#include <opencv2/imgcodecs.hpp>

#include "cnnsvo/gpu/context.hpp"
#include "cnnsvo/gpu/error.hpp"
#include "cnnsvo/io/depth_map_io.hpp"

#include "run_command.hpp"
#include "temp_dir.hpp"

using json = nlohmann::json;
namespace fs = std::filesystem;
using namespace cnnsvo;

namespace {
using cnnsvo::test::countLines;
using cnnsvo::test::runCommand;
using Result = cnnsvo::test::CommandResult;

const fs::path kBin = CNNSVO_BIN_DIR;

bool haveVulkan() { return !gpu::listDevices().empty(); }

class DepthApps : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = cnnsvo::test::uniqueTempPath("depth_apps_" +
                                std::string(::testing::UnitTest::GetInstance()->current_test_info()->name()));
    fs::remove_all(dir_);
    fs::create_directories(dir_);
    image_ = (dir_ / "frame.png").string();
    cv::Mat img(kImageH, kImageW, CV_8UC3);
    for (int y = 0; y < img.rows; ++y)
      for (int x = 0; x < img.cols; ++x)
        img.at<cv::Vec3b>(y, x) = {uchar((x * 7 + y * 3) % 256), uchar((x * x + y) % 256),
                                   uchar((y * 11) % 256)};
    cv::imwrite(image_, img);
  }
  void TearDown() override { fs::remove_all(dir_); }

  Result depth(const std::string& args) {
    return runCommand((kBin / "cnnsvo-depth").string() + " " + args, dir_);
  }
  // The network at 128x64 with random weights on `image_`, outputs at dir/STEM.
  Result depthSmall(const std::string& stem, const std::string& extra) {
    return depth(image_ + " --random-weights 5 --net-size 128x64 -o " + (dir_ / stem).string() +
                 " " + extra);
  }

  static constexpr int kImageW = 200, kImageH = 60;
  fs::path dir_;
  std::string image_;
};

// The four files of one run: sizes and values.
void expectOutputs(const fs::path& stem, int w, int h) {
  const cv::Mat depth = io::readNpy(stem.string() + ".npy");
  ASSERT_EQ(depth.cols, w);
  ASSERT_EQ(depth.rows, h);
  for (int y = 0; y < h; ++y)
    for (int x = 0; x < w; ++x) {
      const float d = depth.at<float>(y, x);
      ASSERT_TRUE(std::isfinite(d) && d > 0 && d <= 80.0f) << d << " at " << x << "," << y;
    }
  const cv::Mat d16 = cv::imread(stem.string() + "_depth16.png", cv::IMREAD_UNCHANGED);
  ASSERT_EQ(d16.type(), CV_16UC1);
  ASSERT_EQ(d16.size(), depth.size());
  EXPECT_NEAR(d16.at<std::uint16_t>(h / 2, w / 2), depth.at<float>(h / 2, w / 2) * 256.0f, 0.51f);
  const cv::Mat color = cv::imread(stem.string() + "_color.png", cv::IMREAD_UNCHANGED);
  ASSERT_EQ(color.type(), CV_8UC3);
  ASSERT_EQ(color.cols, depth.cols);
  ASSERT_GT(color.rows, depth.rows) << "the image, then its colour bar";
  const cv::Mat disp = io::readNpy(stem.string() + "_disp.npy");
  ASSERT_EQ(disp.cols, 128);
  ASSERT_EQ(disp.rows, 64);
  double lo, hi;
  cv::minMaxLoc(disp, &lo, &hi);
  EXPECT_GT(lo, 0.0);
  EXPECT_LT(hi, 0.3);
}
}  // namespace

TEST_F(DepthApps, CpuWritesDepthPngsAndDisparityOfTheRightSizes) {
  const auto r = depthSmall("cpu", "--cpu");
  ASSERT_EQ(r.exit_code, 0) << r.err;
  // No --camera: the KITTI camera scaled to the image, so the depth map has the image's size.
  expectOutputs(dir_ / "cpu", kImageW, kImageH);
  // The colour image's scale is this depth map's nearest depth, and the output says which.
  const cv::Mat depth = io::readNpy((dir_ / "cpu").string() + ".npy");
  double nearest = 0;
  cv::minMaxLoc(depth, &nearest);
  std::ostringstream said;
  said << "brightest at the nearest " << nearest << " m";
  EXPECT_NE(r.out.find(said.str()), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("random weights: the depth means nothing"), std::string::npos) << r.out;

  // The colour bar under the image (its first row: inverse depth 0 at the left to the nearest
  // depth's at the right) says which depth each colour is: the nearest pixel has the bar's
  // right end's colour, the farthest the colour where the bar reaches its inverse depth.
  const cv::Mat color = cv::imread((dir_ / "cpu").string() + "_color.png", cv::IMREAD_COLOR);
  ASSERT_FALSE(color.empty());
  double farthest = 0;
  cv::Point near_px, far_px;
  cv::minMaxLoc(depth, nullptr, &farthest, &near_px, &far_px);
  ASSERT_GT(farthest, 1.5 * nearest) << "a depth range to read the bar over";
  const auto bar = [&](double u) { return color.at<cv::Vec3b>(depth.rows, int(std::lround(u * (depth.cols - 1)))); };
  const auto close = [](cv::Vec3b a, cv::Vec3b b) {
    return std::abs(a[0] - b[0]) <= 8 && std::abs(a[1] - b[1]) <= 8 && std::abs(a[2] - b[2]) <= 8;
  };
  EXPECT_EQ(color.at<cv::Vec3b>(near_px), bar(1.0));
  EXPECT_TRUE(close(color.at<cv::Vec3b>(far_px), bar(nearest / farthest)))
      << color.at<cv::Vec3b>(far_px) << " against " << bar(nearest / farthest);
  EXPECT_FALSE(close(bar(0.0), bar(1.0)));
  // The tick of twice the nearest depth sits under the bar's middle (inverse depth 1/2).
  const int tick_row = depth.rows + 13, middle = int(std::lround(0.5 * (depth.cols - 1)));
  EXPECT_EQ(color.at<cv::Vec3b>(tick_row, middle), cv::Vec3b(0, 0, 0));
  EXPECT_EQ(color.at<cv::Vec3b>(tick_row, middle + 3), cv::Vec3b(255, 255, 255)) << "one pixel wide";
  // Its labels are dark text on white below the gradient, the nearest depth's at the right end.
  int dark = 0, dark_at_right_end = 0;
  for (int y = depth.rows + 15; y < color.rows; ++y)
    for (int x = 0; x < color.cols; ++x) {
      const bool is_dark = color.at<cv::Vec3b>(y, x)[1] < 128;
      dark += is_dark;
      dark_at_right_end += is_dark && x >= color.cols - 10;
    }
  EXPECT_GT(dark, 20);
  EXPECT_GT(dark_at_right_end, 0);
}

TEST_F(DepthApps, VulkanPathAgreesWithCpuAndNamesTheDevice) {
  if (!haveVulkan()) GTEST_SKIP() << "no Vulkan device";
  const auto cpu = depthSmall("cpu", "--cpu");
  ASSERT_EQ(cpu.exit_code, 0) << cpu.err;
  const auto vk = depthSmall("vk", "");
  ASSERT_EQ(vk.exit_code, 0) << vk.err;
  EXPECT_NE(vk.err.find("gpu: device"), std::string::npos) << vk.err;
  expectOutputs(dir_ / "vk", kImageW, kImageH);
  const cv::Mat a = io::readNpy((dir_ / "cpu.npy").string());
  const cv::Mat b = io::readNpy((dir_ / "vk.npy").string());
  EXPECT_LE(cv::norm(a, b, cv::NORM_L2) / cv::norm(a, cv::NORM_L2), 1e-4);
}

TEST_F(DepthApps, CameraFileSetsTheDepthMapSize) {
  const fs::path yaml = dir_ / "cam.yaml";
  std::ofstream(yaml) << "cam_model: Pinhole\ncam_width: 160\ncam_height: 60\n"
                         "cam_fx: 300\ncam_fy: 300\ncam_cx: 80\ncam_cy: 30\n";
  const auto r = depthSmall("cam", "--cpu --camera " + yaml.string());
  ASSERT_EQ(r.exit_code, 0) << r.err;
  expectOutputs(dir_ / "cam", 160, 60);  // the 200-wide image is cropped to the camera
}

TEST_F(DepthApps, UnreadableImageIsAOneLineErrorNamingTheFile) {
  const std::string missing = (dir_ / "no_such_frame.png").string();
  const auto r = depth(missing + " --random-weights 1 --cpu -o " + (dir_ / "x").string());
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_EQ(countLines(r.err), 1) << r.err;
  EXPECT_NE(r.err.find(missing), std::string::npos) << r.err;
  EXPECT_FALSE(fs::exists(dir_ / "x.npy"));
}

TEST_F(DepthApps, ADamagedPngIsOneLineNamingTheChunk) {
  // One byte of the image data flipped: libpng printed "libpng error: ..." on stderr before the
  // program's own error, two lines for one fault. The chunk's CRC refuses it first.
  std::ifstream in(image_, std::ios::binary);
  std::vector<char> bytes((std::istreambuf_iterator<char>(in)), {});
  const std::string idat = "IDAT";
  const auto type = std::search(bytes.begin(), bytes.end(), idat.begin(), idat.end());
  ASSERT_GE(std::distance(bytes.begin(), type), 12) << "an IDAT chunk after the header";
  const auto byte = [](char c) { return std::uint32_t(static_cast<unsigned char>(c)); };
  const std::uint32_t length = (byte(type[-4]) << 24) | (byte(type[-3]) << 16) | (byte(type[-2]) << 8) | byte(type[-1]);
  ASSERT_GT(length, 1000u);
  type[4 + 500] ^= 0x5a;  // a byte of its data
  const fs::path damaged = dir_ / "damaged.png";
  std::ofstream(damaged, std::ios::binary).write(bytes.data(), std::streamsize(bytes.size()));
  const auto r = depth(damaged.string() + " --random-weights 1 --cpu -o " + (dir_ / "x").string());
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_EQ(countLines(r.err), 1) << r.err;
  EXPECT_NE(r.err.find(damaged.string() + ": image: expected an undamaged PNG (the CRC of its IDAT chunk"),
            std::string::npos) << r.err;
}

TEST_F(DepthApps, WeightsAreRequired) {
  const auto r = depth(image_ + " --cpu -o " + (dir_ / "x").string());
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_EQ(countLines(r.err), 1) << r.err;
  EXPECT_NE(r.err.find("--random-weights"), std::string::npos) << r.err;
}

TEST_F(DepthApps, NoVulkanDriverIsAOneLineErrorNamingTheFix) {
  const auto r = runCommand("VK_ICD_FILENAMES=/nonexistent/cnnsvo_no_icd.json " +
                                (kBin / "cnnsvo-depth").string() + " " + image_ +
                                " --random-weights 1 --net-size 64x64 -o " + (dir_ / "x").string(),
                            dir_);
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_EQ(countLines(r.err), 1) << r.err;
  EXPECT_NE(r.err.find(gpu::kNoDeviceFix), std::string::npos) << r.err;
}

TEST_F(DepthApps, CpuRefusesADeviceIndex) {
  const auto r = depth(image_ + " --cpu --random-weights 1 --device 0 -o " + (dir_ / "x").string());
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_EQ(countLines(r.err), 1) << r.err;
  EXPECT_NE(r.err.find("--device: 0 with --cpu: expected a Vulkan run (drop --cpu)"), std::string::npos) << r.err;
  EXPECT_FALSE(fs::exists(dir_ / "x.npy"));
}

TEST_F(DepthApps, BenchRefusesVulkanOptionsWithCpu) {
  // They were ignored: --cpu times the twin, which has no device and convolves directly.
  const std::string bench = (kBin / "cnnsvo-bench-depth").string() + " --size 64x64 --runs 1 --cpu ";
  for (const auto& [args, option] : std::vector<std::pair<std::string, std::string>>{
           {"--device 0", "--device"}, {"--conv3x3 direct", "--conv3x3"}, {"--conv3x3 winograd", "--conv3x3"}}) {
    const auto r = runCommand(bench + args, dir_);
    EXPECT_EQ(r.exit_code, 2) << args;
    EXPECT_EQ(countLines(r.err), 1) << r.err;
    EXPECT_NE(r.err.find(option), std::string::npos) << r.err;
    EXPECT_NE(r.err.find("drop --cpu"), std::string::npos) << r.err;
    EXPECT_TRUE(r.out.empty()) << r.out;
  }
}

TEST_F(DepthApps, BenchJsonOnStdoutWithEveryLayerByScope) {
  if (!haveVulkan()) GTEST_SKIP() << "no Vulkan device";
  const auto r =
      runCommand((kBin / "cnnsvo-bench-depth").string() + " --size 128x64 --runs 1 --json", dir_);
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const json j = json::parse(r.out);  // stdout must be exactly one JSON object
  for (const char* key : {"device", "size", "runs", "median_ms", "budget_ms", "layers"})
    EXPECT_TRUE(j.contains(key)) << key;
  EXPECT_EQ(j["size"], "128x64");
  EXPECT_EQ(j["budget_ms"], 37.0);
  ASSERT_GE(j["layers"].size(), 82u);
  EXPECT_EQ(j["layers"][0]["name"], "prepare_input") << "the camera image is prepared on the device";
  EXPECT_EQ(j["layers"][1]["name"], "model/encoder/Conv");
  EXPECT_EQ(j["layers"].back()["name"], "model/decoder/Conv_15");
  double percent = 0;
  for (const auto& l : j["layers"]) {
    for (const char* key : {"name", "ms", "gflops", "percent"}) ASSERT_TRUE(l.contains(key)) << key;
    percent += l["percent"].get<double>();
  }
  EXPECT_NEAR(percent, 100.0, 0.01);
  EXPECT_NE(r.err.find("verdict"), std::string::npos) << "the table belongs on stderr";
  EXPECT_EQ(j["conv3x3"], "winograd") << "the default algorithm of the 3x3 stride-1 layers";
  // at least the weights: 58,452,008 float parameters
  EXPECT_GE(j["device_bytes"].get<double>(), 58452008.0 * 4);
}

TEST_F(DepthApps, BenchTimesEitherConvolutionAlgorithmAndChecksBoth) {
  if (!haveVulkan()) GTEST_SKIP() << "no Vulkan device";
  const std::string bench = (kBin / "cnnsvo-bench-depth").string();
  const auto r = runCommand(bench + " --size 64x64 --runs 1 --conv3x3 direct --verify --json", dir_);
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const json j = json::parse(r.out);
  EXPECT_EQ(j["conv3x3"], "direct");
  EXPECT_TRUE(j.at("check")["passed"].get<bool>());
  // One row per layer whatever the algorithm (a Winograd layer's three dispatches are summed).
  const json w = json::parse(runCommand(bench + " --size 64x64 --runs 1 --json", dir_).out);
  ASSERT_EQ(w["layers"].size(), j["layers"].size());
  for (size_t i = 0; i < w["layers"].size(); ++i)
    EXPECT_EQ(w["layers"][i]["name"], j["layers"][i]["name"]) << i;
  const auto bad = runCommand(bench + " --size 64x64 --runs 1 --conv3x3 fft", dir_);
  EXPECT_EQ(bad.exit_code, 2);
  EXPECT_EQ(countLines(bad.err), 1) << bad.err;
  EXPECT_NE(bad.err.find("--conv3x3"), std::string::npos) << bad.err;
}

TEST_F(DepthApps, BenchVerifyChecksTheDeviceAgainstTheCpuTwin) {
  if (!haveVulkan()) GTEST_SKIP() << "no Vulkan device";
  const std::string bench = (kBin / "cnnsvo-bench-depth").string();
  const auto r = runCommand(bench + " --size 128x64 --runs 1 --verify --json", dir_);
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const json check = json::parse(r.out).at("check");
  EXPECT_TRUE(check["passed"].get<bool>());
  EXPECT_EQ(check["elements"], 128 * 64) << "disp1 channel 0 at the network size";
  EXPECT_EQ(check["non_finite"], 0);
  EXPECT_LE(check["rel_l2"].get<double>(), check["tolerance"].get<double>());
  EXPECT_GT(check["cpu_ms"].get<double>(), 0.0) << "the twin ran";
  EXPECT_NE(r.err.find("check against the CPU twin"), std::string::npos) << r.err;
  EXPECT_NE(r.err.find(": pass"), std::string::npos) << r.err;
  // Without --verify there is no check; with --cpu there is nothing to check against.
  EXPECT_FALSE(json::parse(runCommand(bench + " --size 64x64 --runs 1 --json", dir_).out).contains("check"));
  const auto cpu = runCommand(bench + " --size 64x64 --runs 1 --cpu --verify", dir_);
  EXPECT_EQ(cpu.exit_code, 2);
  EXPECT_EQ(countLines(cpu.err), 1) << cpu.err;
  EXPECT_NE(cpu.err.find("--verify"), std::string::npos) << cpu.err;
}
