// Dataset readers (KITTI, RobotCar, TUM, EuRoC, folder), image size rule and depth-map files.
// Fixtures are written by the tests into a temporary folder; the real files of
// CNNSVO_DATA_DIR are used where they apply (skipped with a message when absent).
#include <gtest/gtest.h>

#include "temp_dir.hpp"

#include <atomic>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <functional>
#include <iterator>
#include <sstream>
#include <limits>
#include <string>
#include <vector>

#include <csignal>
#include <sys/resource.h>
#include <unistd.h>

#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>
#include <zlib.h>

#include "cnnsvo/error.hpp"
#include "cnnsvo/io/camera_files.hpp"
#include "cnnsvo/io/dataset.hpp"
#include "cnnsvo/io/depth_map_io.hpp"
#include "cnnsvo/io/image_header.hpp"
#include "cnnsvo/io/image_loading.hpp"
#include "input_error.hpp"

namespace fs = std::filesystem;
using cnnsvo::InputError;
using cnnsvo::geometry::PinholeCamera;
using namespace cnnsvo::io;

namespace {

#ifndef CNNSVO_DATA_DIR
#define CNNSVO_DATA_DIR ""
#endif
const std::string kDataDir = CNNSVO_DATA_DIR;

using cnnsvo::test::TempDir;

void writeText(const std::string& path, const std::string& text) {
  fs::create_directories(fs::path(path).parent_path());
  std::ofstream out(path);
  out << text;
  ASSERT_TRUE(out.good()) << path;
}

std::vector<unsigned char> fileBytesOf(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  return std::vector<unsigned char>(std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>());
}

void writeImage(const std::string& path, const cv::Mat& image) {
  fs::create_directories(fs::path(path).parent_path());
  ASSERT_TRUE(cv::imwrite(path, image)) << path;
}

// Distinct, deterministic pixel values (frame k shifts them).
cv::Mat greyPattern(int w, int h, int k = 0) {
  cv::Mat m(h, w, CV_8UC1);
  for (int y = 0; y < h; ++y)
    for (int x = 0; x < w; ++x) m.at<uint8_t>(y, x) = static_cast<uint8_t>((x * 7 + y * 13 + k * 31) % 256);
  return m;
}

cv::Mat colourPattern(int w, int h, int k = 0) {
  cv::Mat m(h, w, CV_8UC3);
  for (int y = 0; y < h; ++y)
    for (int x = 0; x < w; ++x)
      m.at<cv::Vec3b>(y, x) = cv::Vec3b(static_cast<uint8_t>((x * 3 + k) % 256),
                                        static_cast<uint8_t>((y * 11 + k) % 256),
                                        static_cast<uint8_t>((x + y * 2 + 40) % 256));
  return m;
}

bool sameImage(const cv::Mat& a, const cv::Mat& b) {
  return a.size() == b.size() && a.type() == b.type() && cv::norm(a, b, cv::NORM_INF) == 0;
}

std::string cameraYaml(int w, int h, double fx, double cx, double cy, double k1 = 0) {
  std::ostringstream s;
  s << "cam_model: Pinhole\ncam_width: " << w << "\ncam_height: " << h << "\ncam_fx: " << fx
    << "\ncam_fy: " << fx << "\ncam_cx: " << cx << "\ncam_cy: " << cy << "\ncam_d0: " << k1
    << "\ncam_d1: 0.0\ncam_d2: 0.0\ncam_d3: 0.0\n";
  return s.str();
}

// A KITTI pose line: identity rotation, translation (tx, ty, tz).
std::string kittiPose(double tx, double ty, double tz) {
  std::ostringstream s;
  s << "1 0 0 " << tx << " 0 1 0 " << ty << " 0 0 1 " << tz << "\n";
  return s.str();
}

const char* kCalib =
    "P0: 100 0 30 0 0 101 10 0 0 0 1 0\n"
    "P1: 100 0 30 -50 0 101 10 0 0 0 1 0\n"
    "P2: 200 0 31 5 0 201 11 0 0 0 1 0\n"
    "P3: 200 0 31 -45 0 201 11 0 0 0 1 0\n";

// SEQ with image_0 (grey) and image_2 (colour), 3 frames of 70x20, calib.txt, times.txt.
void makeKittiSequence(const std::string& seq, bool with_poses) {
  for (int i = 0; i < 3; ++i) {
    char name[32];
    std::snprintf(name, sizeof(name), "%06d.png", i);
    writeImage(seq + "/image_0/" + name, greyPattern(70, 20, i));
    writeImage(seq + "/image_2/" + name, colourPattern(70, 20, i));
  }
  writeText(seq + "/calib.txt", kCalib);
  writeText(seq + "/times.txt", "0.000000e+00\n1.036602e-01\n2.073204e-01\n");
  if (with_poses) writeText(seq + "/poses.txt", kittiPose(0, 0, 0) + kittiPose(0.1, 0, 1) + kittiPose(0.2, 0, 2));
}

using cnnsvo::test::inputErrorOf;

#define EXPECT_INPUT_ERROR_MENTIONS(statement, text)                          \
  do {                                                                        \
    const std::string msg_ = inputErrorOf([&] { statement; });                \
    EXPECT_NE(msg_.find(text), std::string::npos) << "message: " << msg_;     \
  } while (0)

// Raw .npy writer for fixtures of any dtype/version (the library writes only float32 v1.0).
void writeRawNpy(const std::string& path, const std::string& dict, const std::string& data,
                 int major = 1) {
  std::string header = dict;
  const size_t prefix = major == 1 ? 10 : 12;
  while ((prefix + header.size() + 1) % 64 != 0) header += ' ';
  header += '\n';
  std::ofstream out(path, std::ios::binary);
  out.write("\x93NUMPY", 6);
  out.put(static_cast<char>(major));
  out.put(0);
  const uint32_t len = static_cast<uint32_t>(header.size());
  out.put(static_cast<char>(len & 0xff));
  out.put(static_cast<char>((len >> 8) & 0xff));
  if (major == 2) {
    out.put(static_cast<char>((len >> 16) & 0xff));
    out.put(static_cast<char>((len >> 24) & 0xff));
  }
  out << header << data;
}

template <typename T>
std::string rawBytes(const std::vector<T>& values) {
  return std::string(reinterpret_cast<const char*>(values.data()), values.size() * sizeof(T));
}

// GBRG mosaic of a BGR image: row 0 G B G B ..., row 1 R G R G ...
cv::Mat gbrgMosaic(const cv::Mat& bgr) {
  cv::Mat raw(bgr.rows, bgr.cols, CV_8UC1);
  for (int y = 0; y < bgr.rows; ++y)
    for (int x = 0; x < bgr.cols; ++x) {
      const cv::Vec3b p = bgr.at<cv::Vec3b>(y, x);
      int channel;  // 0 = B, 1 = G, 2 = R
      if (y % 2 == 0) channel = (x % 2 == 0) ? 1 : 0;
      else channel = (x % 2 == 0) ? 2 : 1;
      raw.at<uint8_t>(y, x) = p[channel];
    }
  return raw;
}

// Smooth colour image whose channels are linear in x and y (bilinear demosaicing is exact on it
// away from the border).
cv::Mat linearColour(int w, int h) {
  cv::Mat m(h, w, CV_8UC3);
  for (int y = 0; y < h; ++y)
    for (int x = 0; x < w; ++x)
      m.at<cv::Vec3b>(y, x) = cv::Vec3b(static_cast<uint8_t>(2 * x + 10), static_cast<uint8_t>(3 * y + 20),
                                        static_cast<uint8_t>(x + y + 60));
  return m;
}

// RobotCar folder: stereo.timestamps with `n` frames 62.5 ms apart and stereo/centre images.
std::vector<long long> makeRobotCar(const std::string& dir, int n, const cv::Mat& image) {
  std::vector<long long> stamps;
  std::string text;
  for (int i = 0; i < n; ++i) {
    const long long t = 1418381798076682LL + 62500LL * i;
    stamps.push_back(t);
    text += std::to_string(t) + " 1\n";
    writeImage(dir + "/stereo/centre/" + std::to_string(t) + ".png", image);
  }
  writeText(dir + "/stereo.timestamps", text);
  return stamps;
}

// The options of a makeRobotCar folder: a 32x16 camera YAML written beside it, cropped to it.
// A 32x16 crop camera with focal length 50, or 40 and k1 for the undistortion tests.
DatasetOptions robotCarOptions(const TempDir& dir, double fx = 50, double k1 = 0) {
  writeText(dir / "cam.yaml", cameraYaml(32, 16, fx, 16, 8, k1));
  DatasetOptions options;
  options.camera_yaml = dir / "cam.yaml";
  options.crop_width = 32;
  options.crop_height = 16;
  return options;
}

}  // namespace

// ---------------------------------------------------------------------------------------------
// Format names and detection

TEST(DatasetFormat, NamesRoundTripAndUnknownNameIsAnError) {
  for (auto f : {DatasetFormat::Kitti, DatasetFormat::RobotCar, DatasetFormat::Tum,
                 DatasetFormat::Euroc, DatasetFormat::Folder})
    EXPECT_EQ(parseDatasetFormat(formatName(f)), f);
  EXPECT_INPUT_ERROR_MENTIONS(parseDatasetFormat("kitty"), "kitty");
}

TEST(DatasetFormat, MissingFolderIsAnError) {
  TempDir dir;
  EXPECT_INPUT_ERROR_MENTIONS(openDataset(dir / "nope"), "nope");
}

// ---------------------------------------------------------------------------------------------
// Image size rule

TEST(ImageLoading, WiderImageIsCroppedOnTheRight) {
  const PinholeCamera camera(64, 20, 100, 100, 32, 10);
  const cv::Mat image = greyPattern(70, 20);
  const cv::Mat fitted = fitImageToCamera(image, camera, "x.png");
  ASSERT_EQ(fitted.cols, 64);
  ASSERT_EQ(fitted.rows, 20);
  EXPECT_TRUE(sameImage(fitted, image(cv::Rect(0, 0, 64, 20))));
  EXPECT_TRUE(sameImage(fitImageToCamera(image(cv::Rect(0, 0, 64, 20)), camera, "x.png"),
                        image(cv::Rect(0, 0, 64, 20))));
}

TEST(ImageLoading, OtherSizeMismatchNamesFileAndSizes) {
  const PinholeCamera camera(64, 20, 100, 100, 32, 10);
  const std::string msg = inputErrorOf([&] { fitImageToCamera(greyPattern(70, 21), camera, "dir/f.png"); });
  EXPECT_NE(msg.find("dir/f.png"), std::string::npos) << msg;
  EXPECT_NE(msg.find("image size"), std::string::npos) << msg;
  EXPECT_NE(msg.find("64x20"), std::string::npos) << msg;
  EXPECT_NE(msg.find("70x21"), std::string::npos) << msg;
  EXPECT_INPUT_ERROR_MENTIONS(fitImageToCamera(greyPattern(60, 20), camera, "narrow.png"), "narrow.png");
}

TEST(ImageLoading, MissingOrUndecodableFileIsAnError) {
  TempDir dir;
  EXPECT_INPUT_ERROR_MENTIONS(readImage(dir / "missing.png", false), "missing.png");
  writeText(dir / "garbage.png", "this is not a png");
  EXPECT_INPUT_ERROR_MENTIONS(readImage(dir / "garbage.png", true), "garbage.png");
}

TEST(ImageLoading, ReadsGreyAndColour) {
  TempDir dir;
  const cv::Mat colour = colourPattern(9, 5);
  writeImage(dir / "c.png", colour);
  EXPECT_TRUE(sameImage(readImage(dir / "c.png", true), colour));
  cv::Mat grey;
  cv::cvtColor(colour, grey, cv::COLOR_BGR2GRAY);
  const cv::Mat read_grey = readImage(dir / "c.png", false);
  ASSERT_EQ(read_grey.type(), CV_8UC1);
  EXPECT_LE(cv::norm(read_grey, grey, cv::NORM_INF), 1.0);
}

// ---------------------------------------------------------------------------------------------
// KITTI odometry

TEST(KittiDataset, GreySequenceHasFramesTimesCalibCameraAndPoses) {
  TempDir dir;
  const std::string seq = dir / "seq";
  makeKittiSequence(seq, true);
  const auto ds = openDataset(seq);  // detected from calib.txt + times.txt
  EXPECT_EQ(ds->name().rfind("KITTI odometry", 0), 0u) << ds->name();
  ASSERT_EQ(ds->size(), 3u);
  // P0, width cut to a multiple of 16 (70 -> 64).
  EXPECT_EQ(ds->camera().width(), 64);
  EXPECT_EQ(ds->camera().height(), 20);
  EXPECT_DOUBLE_EQ(ds->camera().fx(), 100);
  EXPECT_DOUBLE_EQ(ds->camera().fy(), 101);
  EXPECT_DOUBLE_EQ(ds->camera().cx(), 30);
  EXPECT_DOUBLE_EQ(ds->camera().cy(), 10);
  const DatasetFrame f = ds->frame(2);
  EXPECT_EQ(f.index, 2);
  EXPECT_EQ(f.file_number, 2);
  EXPECT_DOUBLE_EQ(f.timestamp, 0.2073204);
  EXPECT_TRUE(sameImage(f.image, greyPattern(70, 20, 2)(cv::Rect(0, 0, 64, 20))));
  EXPECT_TRUE(f.color.empty());
  EXPECT_TRUE(f.depth.empty());
  ASSERT_TRUE(f.T_world_cam_gt.has_value());
  EXPECT_NEAR((f.T_world_cam_gt->translation() - cnnsvo::geometry::Vec3(0.2, 0, 2)).norm(), 0, 1e-12);
  const auto gt = ds->groundTruth();
  ASSERT_TRUE(gt.has_value());
  ASSERT_EQ(gt->size(), 3u);
  EXPECT_DOUBLE_EQ(gt->times[1], 0.1036602);
  EXPECT_EQ(gt->frame_indices[1], 1);
  EXPECT_NEAR(gt->poses[1].translation().z(), 1.0, 1e-12);
}

TEST(KittiDataset, ColourOptionReadsImage2WithP2) {
  TempDir dir;
  const std::string seq = dir / "seq";
  makeKittiSequence(seq, false);
  DatasetOptions options;
  options.color = true;
  const auto ds = openDataset(seq, options);
  EXPECT_DOUBLE_EQ(ds->camera().fx(), 200);
  EXPECT_DOUBLE_EQ(ds->camera().cx(), 31);
  const DatasetFrame f = ds->frame(1);
  const cv::Mat expected = colourPattern(70, 20, 1)(cv::Rect(0, 0, 64, 20));
  EXPECT_TRUE(sameImage(f.color, expected));
  cv::Mat grey;
  cv::cvtColor(expected, grey, cv::COLOR_BGR2GRAY);
  EXPECT_TRUE(sameImage(f.image, grey));
  EXPECT_FALSE(ds->groundTruth().has_value());
  EXPECT_FALSE(f.T_world_cam_gt.has_value());
}

TEST(KittiDataset, CameraYamlOverridesCalib) {
  TempDir dir;
  const std::string seq = dir / "seq";
  makeKittiSequence(seq, false);
  writeText(dir / "cam.yaml", cameraYaml(48, 20, 55.5, 24, 10));
  DatasetOptions options;
  options.camera_yaml = dir / "cam.yaml";
  const auto ds = openDataset(seq, options);
  EXPECT_DOUBLE_EQ(ds->camera().fx(), 55.5);
  EXPECT_EQ(ds->frame(0).image.cols, 48);
}

TEST(KittiDataset, BenchmarkLayoutFindsPosesFolder) {
  TempDir dir;
  const std::string seq = dir / "dataset/sequences/07";
  makeKittiSequence(seq, false);
  writeText(dir / "dataset/poses/07.txt", kittiPose(1, 2, 3) + kittiPose(4, 5, 6) + kittiPose(7, 8, 9));
  for (const std::string& path : {seq, seq + "/"}) {
    const auto ds = openDataset(path);
    const auto gt = ds->groundTruth();
    ASSERT_TRUE(gt.has_value()) << path;
    ASSERT_EQ(gt->size(), 3u);
    EXPECT_NEAR(gt->poses[2].translation().y(), 8.0, 1e-12);
    EXPECT_NE(gt->source.find("07.txt"), std::string::npos);
  }
}

TEST(KittiDataset, GroundTruthOptionOverridesPosesTxt) {
  TempDir dir;
  const std::string seq = dir / "seq";
  makeKittiSequence(seq, true);
  writeText(dir / "other.txt", kittiPose(9, 0, 0) + kittiPose(9, 1, 0) + kittiPose(9, 2, 0));
  DatasetOptions options;
  options.ground_truth = dir / "other.txt";
  const auto ds = openDataset(seq, options);
  EXPECT_NEAR(ds->frame(1).T_world_cam_gt->translation().x(), 9.0, 1e-12);
}

TEST(KittiDataset, GroundTruthWithWrongPoseCountIsAnError) {
  TempDir dir;
  const std::string seq = dir / "seq";
  makeKittiSequence(seq, false);
  writeText(seq + "/poses.txt", kittiPose(0, 0, 0) + kittiPose(1, 0, 0));
  EXPECT_INPUT_ERROR_MENTIONS(openDataset(seq), "poses.txt");
  // One pose too many is another sequence's file as well, not poses to assign by order.
  writeText(seq + "/poses.txt", kittiPose(0, 0, 0) + kittiPose(1, 0, 0) + kittiPose(2, 0, 0) +
                                    kittiPose(3, 0, 0));
  EXPECT_INPUT_ERROR_MENTIONS(openDataset(seq), "poses.txt");
}

TEST(KittiDataset, MissingCalibIsAnErrorNamingTheFile) {
  TempDir dir;
  const std::string seq = dir / "seq";
  makeKittiSequence(seq, false);
  fs::remove(seq + "/calib.txt");
  DatasetOptions options;
  options.format = DatasetFormat::Kitti;
  EXPECT_INPUT_ERROR_MENTIONS(openDataset(seq, options), "calib.txt");
  // Detected by its image_0/ too, so the message names calib.txt rather than "no images".
  EXPECT_INPUT_ERROR_MENTIONS(openDataset(seq), "calib.txt");
}

TEST(KittiDataset, MissingTimesOrImageFolderIsAnErrorNamingTheFile) {
  TempDir dir;
  const std::string seq = dir / "seq";
  makeKittiSequence(seq, false);
  DatasetOptions options;
  options.format = DatasetFormat::Kitti;
  fs::remove_all(seq + "/image_0");
  EXPECT_INPUT_ERROR_MENTIONS(openDataset(seq, options), "image_0");
  fs::remove(seq + "/times.txt");
  options.color = true;
  EXPECT_INPUT_ERROR_MENTIONS(openDataset(seq, options), "times.txt");
}

TEST(KittiDataset, MissingImageOfATimeLineIsAnError) {
  TempDir dir;
  const std::string seq = dir / "seq";
  makeKittiSequence(seq, false);
  fs::remove(seq + "/image_0/000002.png");
  EXPECT_INPUT_ERROR_MENTIONS(openDataset(seq), "000002.png");
}

TEST(KittiDataset, AnImageWithoutItsLineInTimesTxtIsAnError) {
  TempDir dir;
  const std::string seq = dir / "seq";
  makeKittiSequence(seq, false);
  writeImage(seq + "/image_0/000003.png", greyPattern(70, 20, 3));
  EXPECT_INPUT_ERROR_MENTIONS(openDataset(seq), "times.txt: line count: expected one time per image");
}

TEST(ImageFiles, ATruncatedPngIsAnErrorNamingTheFileAndLibpngStaysSilent) {
  TempDir dir;
  const std::string png = dir / "a.png";
  writeImage(png, greyPattern(70, 20, 1));
  const auto size = fs::file_size(png);
  fs::resize_file(png, size / 2);
  testing::internal::CaptureStderr();
  EXPECT_INPUT_ERROR_MENTIONS(readImage(png, false), "a.png: image: expected a complete PNG");
  EXPECT_EQ(testing::internal::GetCapturedStderr(), "");
  // A PNG with its IEND but garbage in between still fails as undecodable.
  std::string bytes;
  {
    std::ifstream in(png, std::ios::binary);
    bytes.assign((std::istreambuf_iterator<char>(in)), {});
  }
  writeText(png, bytes.substr(0, 33) + std::string(10, 'x'));
  EXPECT_INPUT_ERROR_MENTIONS(readImage(png, false), "a.png");
  EXPECT_INPUT_ERROR_MENTIONS(readImage(dir.str(), false), "an existing image file");
}

TEST(ImageFiles, DamagedImageDataIsOneErrorLineWithWhatTheDecoderSaid) {
  TempDir dir;
  // A PNG whose compressed IDAT data is damaged under a valid CRC: libpng finds it while
  // decoding and prints "libpng error: ..." itself, which made the error two lines.
  const std::string png = dir / "a.png";
  writeImage(png, greyPattern(70, 20, 1));
  std::string bytes;
  {
    std::ifstream in(png, std::ios::binary);
    bytes.assign((std::istreambuf_iterator<char>(in)), {});
  }
  const size_t idat = bytes.find("IDAT");
  ASSERT_NE(idat, std::string::npos);
  const size_t length = (size_t(std::uint8_t(bytes[idat - 4])) << 24) | (size_t(std::uint8_t(bytes[idat - 3])) << 16) |
                        (size_t(std::uint8_t(bytes[idat - 2])) << 8) | size_t(std::uint8_t(bytes[idat - 1]));
  ASSERT_GT(length, 8u);
  for (size_t k = idat + 4 + length / 2; k < idat + 4 + length; ++k) bytes[k] = char(~bytes[k]);
  const uLong crc = crc32(crc32(0L, Z_NULL, 0), reinterpret_cast<const Bytef*>(&bytes[idat]), uInt(4 + length));
  for (int k = 0; k < 4; ++k) bytes[idat + 4 + length + size_t(k)] = char((crc >> (24 - 8 * k)) & 0xFF);
  writeText(png, bytes);
  testing::internal::CaptureStderr();
  EXPECT_INPUT_ERROR_MENTIONS(readImage(png, false), "a.png: image: expected an undamaged image (its decoder says: libpng");
  EXPECT_EQ(testing::internal::GetCapturedStderr(), "");

  // A JPEG whose scan data stops short before its end marker: libjpeg fills the missing rows
  // with grey and warns on stderr ("Corrupt JPEG data: premature end of data segment"); that
  // image is damaged too.
  const std::string jpg = dir / "a.jpg";
  cv::Mat noise(96, 128, CV_8UC1);
  cv::randu(noise, 0, 255);
  std::vector<unsigned char> jpeg;
  ASSERT_TRUE(cv::imencode(".jpg", noise, jpeg));
  ASSERT_GT(jpeg.size(), 4000u);
  std::string cut(jpeg.begin(), jpeg.begin() + long(jpeg.size() / 2));
  cut += std::string("\xFF\xD9");
  writeText(jpg, cut);
  testing::internal::CaptureStderr();
  EXPECT_INPUT_ERROR_MENTIONS(readImage(jpg, false), "a.jpg: image: expected an undamaged image (its decoder says: ");
  EXPECT_EQ(testing::internal::GetCapturedStderr(), "");
  // Stray bytes before the end marker: libjpeg decodes the whole image and says so on stderr
  // ("Corrupt JPEG data: 2 extraneous bytes before marker 0xd9"): read, its line passed on.
  std::string stray(jpeg.begin(), jpeg.end() - 2);
  stray += std::string("\x12\x34\xFF\xD9");
  writeText(jpg, stray);
  testing::internal::CaptureStderr();
  EXPECT_EQ(readImage(jpg, false).size(), cv::Size(128, 96));
  EXPECT_NE(testing::internal::GetCapturedStderr().find("extraneous bytes"), std::string::npos);
  // The whole JPEG reads, and says nothing.
  writeText(jpg, std::string(jpeg.begin(), jpeg.end()));
  testing::internal::CaptureStderr();
  EXPECT_EQ(readImage(jpg, false).size(), cv::Size(128, 96));
  EXPECT_EQ(testing::internal::GetCapturedStderr(), "");
}

TEST(ImageFiles, AnImageLargerThanACameraImageIsRefusedFromItsHeaderBeforeItIsDecoded) {
  TempDir dir;
  // 8192 pixels wide is read; 8193 is not.
  writeImage(dir / "wide.png", cv::Mat(1, kMaxImageSide, CV_8UC1, cv::Scalar(7)));
  EXPECT_EQ(readImage(dir / "wide.png", false).cols, kMaxImageSide);
  writeImage(dir / "wider.png", cv::Mat(1, kMaxImageSide + 1, CV_8UC1, cv::Scalar(7)));
  EXPECT_INPUT_ERROR_MENTIONS(readImage(dir / "wider.png", false),
                              "wider.png: image: expected an image of at most 8192x8192 pixels (a camera image), found 8193x1");
  writeImage(dir / "wider.pgm", cv::Mat(1, kMaxImageSide + 1, CV_8UC1, cv::Scalar(7)));
  EXPECT_INPUT_ERROR_MENTIONS(readImage(dir / "wider.pgm", false),
                              "wider.pgm: image: expected an image of at most 8192x8192 pixels (a camera image), found 8193x1");
  // A format whose header is not read (TIFF) is measured once decoded.
  if (cv::haveImageWriter(".tiff")) {
    writeImage(dir / "wider.tiff", cv::Mat(1, kMaxImageSide + 1, CV_8UC1, cv::Scalar(7)));
    EXPECT_FALSE(imageHeaderSize(fileBytesOf(dir / "wider.tiff")));
    EXPECT_INPUT_ERROR_MENTIONS(readImage(dir / "wider.tiff", false),
                                "wider.tiff: image: expected an image of at most 8192x8192 pixels (a camera image), found 8193x1");
  }
  // A PNG whose header says 30000x30000 (its CRC right, its pixel data a 1x1 image's): refused
  // from the header, so nothing of that size is allocated.
  std::vector<unsigned char> png;
  ASSERT_TRUE(cv::imencode(".png", cv::Mat(1, 1, CV_8UC1, cv::Scalar(7)), png));
  for (int k = 0; k < 2; ++k)
    for (int i = 0; i < 4; ++i) png[size_t(16 + 4 * k + i)] = static_cast<unsigned char>((30000u >> (24 - 8 * i)) & 0xff);
  const uLong crc = crc32(crc32(0L, Z_NULL, 0), &png[12], 17);
  for (int i = 0; i < 4; ++i) png[size_t(29 + i)] = static_cast<unsigned char>((crc >> (24 - 8 * i)) & 0xff);
  writeText(dir / "huge.png", std::string(png.begin(), png.end()));
  EXPECT_INPUT_ERROR_MENTIONS(readImage(dir / "huge.png", true), "huge.png: image: expected an image of at most "
                                                                  "8192x8192 pixels (a camera image), found 30000x30000");
}

std::vector<unsigned char> encoded(const std::string& ext, const cv::Mat& image, const std::vector<int>& params = {}) {
  std::vector<unsigned char> bytes;
  EXPECT_TRUE(cv::imencode(ext, image, bytes, params)) << ext;
  return bytes;
}

TEST(ImageHeader, TheSizeEachFormatStatesIsTheImagesSize) {
  // 37x23, an odd size whose width and height differ, as OpenCV writes each format.
  const cv::Mat grey(23, 37, CV_8UC1, cv::Scalar(90)), colour(23, 37, CV_8UC3, cv::Scalar(10, 90, 200));
  const std::vector<std::pair<std::string, std::vector<unsigned char>>> files = {
      {"png", encoded(".png", grey)},
      {"png colour", encoded(".png", colour)},
      {"jpeg", encoded(".jpg", grey)},  // JFIF APP0, quantisation and Huffman tables before SOF0
      {"progressive jpeg", encoded(".jpg", colour, {cv::IMWRITE_JPEG_PROGRESSIVE, 1})},  // SOF2
      {"pgm", encoded(".pgm", grey)},
      {"ascii pgm", encoded(".pgm", grey, {cv::IMWRITE_PXM_BINARY, 0})},
      {"ppm", encoded(".ppm", colour)},
      {"bmp", encoded(".bmp", colour)},
  };
  for (const auto& [name, bytes] : files) {
    SCOPED_TRACE(name);
    const auto size = imageHeaderSize(bytes);
    ASSERT_TRUE(size);
    EXPECT_EQ(size->width, 37u);
    EXPECT_EQ(size->height, 23u);
    const cv::Mat decoded = cv::imdecode(bytes, cv::IMREAD_UNCHANGED);
    EXPECT_EQ(decoded.cols, 37);
    EXPECT_EQ(decoded.rows, 23);
  }
}

TEST(ImageHeader, CommentsFillBytesAndTopDownRowsAreRead) {
  // PNM: comments between the fields, which may also stand on one line.
  const std::string pgm = "P2\n# a comment\n37 # width\n# another\n23\n255\n";
  std::string body;
  for (int i = 0; i < 37 * 23; ++i) body += "7 ";
  const std::vector<unsigned char> ascii(pgm.begin(), pgm.end()), ascii_image = [&] {
    const std::string t = pgm + body;
    return std::vector<unsigned char>(t.begin(), t.end());
  }();
  ASSERT_TRUE(imageHeaderSize(ascii));
  EXPECT_EQ(imageHeaderSize(ascii)->width, 37u);
  EXPECT_EQ(imageHeaderSize(ascii)->height, 23u);
  EXPECT_EQ(cv::imdecode(ascii_image, cv::IMREAD_GRAYSCALE).size(), cv::Size(37, 23)) << "OpenCV reads it the same";
  // JPEG: fill bytes (0xFF) before a marker are allowed (T.81 B.1.1.2).
  std::vector<unsigned char> jpeg = encoded(".jpg", cv::Mat(23, 37, CV_8UC1, cv::Scalar(90)));
  jpeg.insert(jpeg.begin() + 2, {0xFF, 0xFF, 0xFF});
  ASSERT_TRUE(imageHeaderSize(jpeg));
  EXPECT_EQ(imageHeaderSize(jpeg)->width, 37u);
  EXPECT_EQ(imageHeaderSize(jpeg)->height, 23u);
  // BMP: a negative height is a top-down image of that many rows.
  std::vector<unsigned char> bmp = encoded(".bmp", cv::Mat(23, 37, CV_8UC3, cv::Scalar(1, 2, 3)));
  const std::int32_t top_down = -23;
  std::memcpy(&bmp[22], &top_down, 4);  // little-endian, as the file is, on this machine
  ASSERT_TRUE(imageHeaderSize(bmp));
  EXPECT_EQ(imageHeaderSize(bmp)->height, 23u);
}

TEST(ImageHeader, AHeaderTooShortOrMalformedOrAnotherFormatSaysNothing) {
  const std::vector<unsigned char> jpeg = encoded(".jpg", cv::Mat(23, 37, CV_8UC1, cv::Scalar(90)));
  const std::vector<unsigned char> png = encoded(".png", cv::Mat(23, 37, CV_8UC1, cv::Scalar(90)));
  auto prefix = [](const std::vector<unsigned char>& b, size_t n) { return std::vector<unsigned char>(b.begin(), b.begin() + long(n)); };
  EXPECT_FALSE(imageHeaderSize({}));
  EXPECT_FALSE(imageHeaderSize(prefix(png, 20)));
  EXPECT_FALSE(imageHeaderSize(prefix(jpeg, 3)));
  EXPECT_FALSE(imageHeaderSize(prefix(jpeg, 20))) << "ends inside the segments before SOF0";
  const std::string no_height = "P5\n37\n", text = "P5 is a parking level\n", huge = "P5 99999999999 1\n255\n";
  EXPECT_FALSE(imageHeaderSize(std::vector<unsigned char>(no_height.begin(), no_height.end())));
  EXPECT_FALSE(imageHeaderSize(std::vector<unsigned char>(text.begin(), text.end())));
  EXPECT_FALSE(imageHeaderSize(std::vector<unsigned char>(huge.begin(), huge.end()))) << "over 32 bits";
}

// The JPEG's segments (marker and contents, SOI and what follows the first SOS excluded), and
// the bytes from SOS on.
struct JpegSegments {
  std::vector<std::vector<unsigned char>> segments;
  std::vector<unsigned char> scan;
};
JpegSegments jpegSegments(const std::vector<unsigned char>& b) {
  JpegSegments j;
  size_t at = 2;
  while (at + 4 <= b.size() && b[at + 1] != 0xDA) {
    const size_t length = size_t(b[at + 2]) << 8 | b[at + 3];
    j.segments.emplace_back(b.begin() + long(at), b.begin() + long(at + 2 + length));
    at += 2 + length;
  }
  j.scan.assign(b.begin() + long(at), b.end());
  return j;
}
std::vector<unsigned char> jpegOf(const std::vector<std::vector<unsigned char>>& segments,
                                  const std::vector<unsigned char>& scan) {
  std::vector<unsigned char> b = {0xFF, 0xD8};
  for (const auto& s : segments) b.insert(b.end(), s.begin(), s.end());
  b.insert(b.end(), scan.begin(), scan.end());
  return b;
}

TEST(ImageHeader, AJpegsFrameIsFoundWhereLibjpegFindsIt) {
  const std::vector<unsigned char> jpeg = encoded(".jpg", cv::Mat(23, 37, CV_8UC1, cv::Scalar(90)));
  JpegSegments j = jpegSegments(jpeg);
  const auto sof = std::find_if(j.segments.begin(), j.segments.end(), [](const auto& s) { return s[1] == 0xC0; });
  ASSERT_NE(sof, j.segments.end());
  const std::vector<unsigned char> frame = *sof;
  j.segments.erase(sof);
  // The frame header after the Huffman tables (DHT, 0xC4, is not a frame), after a TEM and an
  // RST0 (standalone: no length), stray bytes and a stuffed 0xFF 0x00 (skipped, as libjpeg does).
  auto segments = j.segments;
  segments.push_back({0xFF, 0x01});
  segments.push_back({0xFF, 0xD0});
  segments.push_back({0x12, 0x34, 0xFF, 0x00});
  segments.push_back(frame);
  const std::vector<unsigned char> moved = jpegOf(segments, j.scan);
  ASSERT_TRUE(std::any_of(j.segments.begin(), j.segments.end(), [](const auto& s) { return s[1] == 0xC4; }));
  const cv::Mat decoded = cv::imdecode(moved, cv::IMREAD_GRAYSCALE);
  EXPECT_EQ(decoded.size(), cv::Size(37, 23)) << "libjpeg reads it (with a warning)";
  ASSERT_TRUE(imageHeaderSize(moved));
  EXPECT_EQ(imageHeaderSize(moved)->width, 37u);
  EXPECT_EQ(imageHeaderSize(moved)->height, 23u);
  // Each start-of-frame type counts (progressive, lossless, arithmetic: C1-C3, C5-C7, C9-CB,
  // CD-CF), and the tables between them do not (C4 DHT, C8 JPG, CC DAC).
  for (int marker = 0xC0; marker <= 0xCF; ++marker) {
    auto as = j.segments;
    auto f = frame;
    f[1] = static_cast<unsigned char>(marker);
    as.push_back(f);
    const bool is_frame = marker != 0xC4 && marker != 0xC8 && marker != 0xCC;
    EXPECT_EQ(bool(imageHeaderSize(jpegOf(as, j.scan))), is_frame) << std::hex << marker;
  }
  // Nothing past the scan: a frame header after SOS or EOI is not looked for.
  auto after = j.segments;
  after.push_back({0xFF, 0xD9});
  after.push_back(frame);
  EXPECT_FALSE(imageHeaderSize(jpegOf(after, j.scan)));
}

TEST(ImageHeader, PnmCommentsEndedByACarriageReturnAndEveryBmpInfoHeader) {
  const std::string cr = "P5\r# a comment ended by CR\r37\r23\r255\r";
  const auto pnm = imageHeaderSize(std::vector<unsigned char>(cr.begin(), cr.end()));
  ASSERT_TRUE(pnm);
  EXPECT_EQ(pnm->width, 37u);
  EXPECT_EQ(pnm->height, 23u);
  // BMP: the 12-byte core header (16-bit sides at 18 and 20), and the 40-byte header and its
  // successors (V4 108, V5 124: 32-bit sides at 18 and 22).
  auto bmp = [](std::uint32_t info, std::uint32_t width, std::uint32_t height, bool core) {
    std::vector<unsigned char> b(40, 0);
    b[0] = 'B';
    b[1] = 'M';
    auto le = [&](size_t at, std::uint32_t v, int bytes) {
      for (int i = 0; i < bytes; ++i) b[at + size_t(i)] = static_cast<unsigned char>(v >> (8 * i));
    };
    le(14, info, 4);
    if (core) {
      le(18, width, 2);
      le(20, height, 2);
    } else {
      le(18, width, 4);
      le(22, height, 4);
    }
    return b;
  };
  for (const auto& [info, core] : std::vector<std::pair<std::uint32_t, bool>>{{12, true}, {40, false}, {108, false}, {124, false}}) {
    SCOPED_TRACE(info);
    const auto size = imageHeaderSize(bmp(info, 37, 23, core));
    ASSERT_TRUE(size);
    EXPECT_EQ(size->width, 37u);
    EXPECT_EQ(size->height, 23u);
  }
  EXPECT_FALSE(imageHeaderSize(bmp(20, 37, 23, false))) << "no such header";
}

TEST(ImageFiles, AJpegPnmOrBmpClaimingAHugeImageIsRefusedFromItsHeader) {
  // Each file states 40000x40000 and holds a 1x1 image's data (or none): refused from the
  // header with its size. (Without the header check OpenCV's own limit, 2^30 pixels, refuses
  // it in other words; at 30000x30000, under that limit, libjpeg decoded the JPEG, 2.7 GB.)
  TempDir dir;
  auto put16 = [](std::vector<unsigned char>& b, size_t at, std::uint32_t v) {
    b[at] = static_cast<unsigned char>(v >> 8);
    b[at + 1] = static_cast<unsigned char>(v & 0xff);
  };
  std::vector<unsigned char> jpeg = encoded(".jpg", cv::Mat(1, 1, CV_8UC1, cv::Scalar(7)));
  size_t sof = 2;
  while (!(jpeg[sof] == 0xFF && jpeg[sof + 1] == 0xC0)) sof += 2 + (size_t(jpeg[sof + 2]) << 8 | jpeg[sof + 3]);
  put16(jpeg, sof + 5, 40000);  // height
  put16(jpeg, sof + 7, 40000);  // width
  writeText(dir / "huge.jpg", std::string(jpeg.begin(), jpeg.end()));
  writeText(dir / "huge.pgm", "P5\n40000 40000\n255\n" + std::string(1, '\7'));
  std::vector<unsigned char> bmp = encoded(".bmp", cv::Mat(1, 1, CV_8UC3, cv::Scalar(1, 2, 3)));
  const std::int32_t side = 40000;
  std::memcpy(&bmp[18], &side, 4);
  std::memcpy(&bmp[22], &side, 4);
  writeText(dir / "huge.bmp", std::string(bmp.begin(), bmp.end()));
  for (const std::string name : {"huge.jpg", "huge.pgm", "huge.bmp"}) {
    SCOPED_TRACE(name);
    EXPECT_INPUT_ERROR_MENTIONS(readImage(dir / name, true), name + ": image: expected an image of at most 8192x8192 "
                                                                   "pixels (a camera image), found 40000x40000");
  }
  // A format whose header is not read (PAM) stating as much: OpenCV's own refusal, which threw
  // its own two-line exception, is now the one-line error naming the file.
  writeText(dir / "huge.pam", "P7\nWIDTH 40000\nHEIGHT 40000\nDEPTH 1\nMAXVAL 255\nTUPLTYPE GRAYSCALE\nENDHDR\n\7");
  EXPECT_FALSE(imageHeaderSize(fileBytesOf(dir / "huge.pam")));
  EXPECT_INPUT_ERROR_MENTIONS(readImage(dir / "huge.pam", false),
                              "huge.pam: image: expected an image OpenCV can decode of at most 8192x8192 pixels "
                              "(OpenCV refused its header)");
}

TEST(KittiDataset, ImageOfWrongSizeIsAnErrorNamingTheFile) {
  TempDir dir;
  const std::string seq = dir / "seq";
  makeKittiSequence(seq, false);
  writeImage(seq + "/image_0/000001.png", greyPattern(70, 19));
  const auto ds = openDataset(seq);
  EXPECT_NO_THROW(ds->frame(0));
  const std::string msg = inputErrorOf([&] { ds->frame(1); });
  EXPECT_NE(msg.find("000001.png"), std::string::npos) << msg;
  EXPECT_NE(msg.find("image size"), std::string::npos) << msg;
}

TEST(KittiDataset, DepthMapsFromSeqDepthFolder) {
  TempDir dir;
  const std::string seq = dir / "seq";
  makeKittiSequence(seq, false);
  fs::create_directories(seq + "/depth");
  cv::Mat d1(20, 64, CV_32FC1, cv::Scalar(5.5f));
  writeNpy(seq + "/depth/depth_1.npy", d1);
  cv::Mat d2(20, 70, CV_16UC1, cv::Scalar(512));  // 2 m, wider: cropped
  writeImage(seq + "/depth/000002.png", d2);
  const auto ds = openDataset(seq);
  EXPECT_TRUE(ds->frame(0).depth.empty());
  const cv::Mat got1 = ds->frame(1).depth;
  ASSERT_EQ(got1.type(), CV_32FC1);
  ASSERT_EQ(got1.size(), cv::Size(64, 20));
  EXPECT_FLOAT_EQ(got1.at<float>(7, 30), 5.5f);
  const cv::Mat got2 = ds->frame(2).depth;
  ASSERT_EQ(got2.size(), cv::Size(64, 20));
  EXPECT_FLOAT_EQ(got2.at<float>(19, 63), 2.0f);

  // --depth-dir replaces SEQ/depth.
  fs::create_directories(dir / "other");
  writeNpy(dir / "other/depth_0.npy", cv::Mat(20, 64, CV_32FC1, cv::Scalar(9.0f)));
  DatasetOptions options;
  options.depth_dir = dir / "other";
  const auto ds2 = openDataset(seq, options);
  EXPECT_FLOAT_EQ(ds2->frame(0).depth.at<float>(0, 0), 9.0f);
  EXPECT_TRUE(ds2->frame(1).depth.empty());
}

TEST(KittiDataset, GroundTruthDepthFromSeqDepthGtKeepsSkyAsNaN) {
  TempDir dir;
  const std::string seq = dir / "seq";
  makeKittiSequence(seq, false);
  fs::create_directories(seq + "/depth_gt");
  cv::Mat gt(20, 64, CV_32FC1, cv::Scalar(7.25f));
  gt.rowRange(0, 5).setTo(std::numeric_limits<float>::infinity());  // sky
  writeNpy(seq + "/depth_gt/depth_2.npy", gt);
  const auto ds = openDataset(seq);
  EXPECT_TRUE(ds->frame(0).depth_gt.empty());
  EXPECT_TRUE(ds->frame(2).depth.empty()) << "ground truth is not the predicted depth";
  const cv::Mat got = ds->frame(2).depth_gt;
  ASSERT_EQ(got.size(), cv::Size(64, 20));
  EXPECT_FLOAT_EQ(got.at<float>(10, 3), 7.25f);
  EXPECT_TRUE(std::isnan(got.at<float>(2, 3)));
  DatasetOptions missing;
  missing.depth_gt_dir = dir / "nope";
  EXPECT_THROW(openDataset(seq, missing), InputError);
}

TEST(KittiDataset, SkipFramesKeepsFileNumbers) {
  TempDir dir;
  const std::string seq = dir / "seq";
  makeKittiSequence(seq, true);
  DatasetOptions options;
  options.skip_frames = 1;
  const auto ds = openDataset(seq, options);
  ASSERT_EQ(ds->size(), 2u);
  const auto f = ds->frame(0);
  EXPECT_EQ(f.index, 0);
  EXPECT_EQ(f.file_number, 1);
  EXPECT_TRUE(sameImage(f.image, greyPattern(70, 20, 1)(cv::Rect(0, 0, 64, 20))));
  EXPECT_NEAR(f.T_world_cam_gt->translation().z(), 1.0, 1e-12);
}

// ---------------------------------------------------------------------------------------------
// Oxford RobotCar

TEST(RobotCarBayer, GbrgIsOpenCvBayerGR) {
  // The naming trap, pinned down: OpenCV's BayerGR (= BayerGBRG) decodes a GBRG mosaic.
  const cv::Mat colour(8, 8, CV_8UC3, cv::Scalar(30, 120, 200));
  cv::Mat out;
  cv::cvtColor(gbrgMosaic(colour), out, cv::COLOR_BayerGR2BGR);
  EXPECT_EQ(out.at<cv::Vec3b>(4, 4), cv::Vec3b(30, 120, 200));
  cv::cvtColor(gbrgMosaic(colour), out, cv::COLOR_BayerGB2BGR);
  EXPECT_NE(out.at<cv::Vec3b>(4, 4), cv::Vec3b(30, 120, 200));
}

TEST(RobotCarDataset, DemosaicsCropsSkipsAndTimesRelativeToFirstKeptFrame) {
  TempDir dir;
  const cv::Mat truth = linearColour(40, 24);
  makeRobotCar(dir.str(), 5, gbrgMosaic(truth));
  DatasetOptions options = robotCarOptions(dir);
  options.skip_frames = 2;
  const auto ds = openDataset(dir.str(), options);  // detected from stereo/centre
  EXPECT_EQ(ds->name().rfind("Oxford RobotCar", 0), 0u) << ds->name();
  ASSERT_EQ(ds->size(), 3u);
  const DatasetFrame f = ds->frame(0);
  EXPECT_EQ(f.file_number, 2);
  EXPECT_DOUBLE_EQ(f.timestamp, 0.0);
  EXPECT_DOUBLE_EQ(ds->frame(1).timestamp, 0.0625);
  EXPECT_DOUBLE_EQ(ds->frame(2).timestamp, 0.125);
  ASSERT_EQ(f.color.type(), CV_8UC3);
  ASSERT_EQ(f.color.size(), cv::Size(32, 16));
  // Centre crop offset (40-32)/2 = 4, (24-16)/2 = 4; demosaicing is exact on linear colour.
  const cv::Mat expected = truth(cv::Rect(4, 4, 32, 16));
  EXPECT_LE(cv::norm(f.color, expected, cv::NORM_INF), 1.0);
  EXPECT_EQ(f.color.at<cv::Vec3b>(5, 7), expected.at<cv::Vec3b>(5, 7));
  cv::Mat grey;
  cv::cvtColor(f.color, grey, cv::COLOR_BGR2GRAY);
  EXPECT_TRUE(sameImage(f.image, grey));
}

namespace {
// A three-frame RobotCar folder whose stereo.timestamps is `timestamps`; the options that read
// all of it.
DatasetOptions robotCarWithTimestamps(const TempDir& dir, const std::string& timestamps) {
  makeRobotCar(dir.str(), 3, gbrgMosaic(linearColour(40, 24)));
  writeText(dir / "stereo.timestamps", timestamps);
  DatasetOptions options = robotCarOptions(dir);
  options.skip_frames = 0;
  return options;
}
}  // namespace

TEST(RobotCarDataset, AnOverlongTimestampNamesItsLine) {
  TempDir dir;
  const DatasetOptions options =
      robotCarWithTimestamps(dir, "1418381798076682 1\n14183817980766820000 1\n1418381798201682 1\n");
  try {
    openDataset(dir.str(), options);
    ADD_FAILURE() << "a 20-digit timestamp was accepted";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("stereo.timestamps:2"), std::string::npos) << e.what();
  }
}

TEST(RobotCarDataset, ATimestampOutOfOrderNamesItsLine) {
  TempDir dir;
  const DatasetOptions options =
      robotCarWithTimestamps(dir, "1418381798076682 1\n1418381798201682 1\n1418381798139182 1\n");
  EXPECT_INPUT_ERROR_MENTIONS(openDataset(dir.str(), options), "stereo.timestamps:3: timestamp");
}

TEST(RobotCarDataset, DefaultSkipIs200Frames) {
  TempDir dir;
  makeRobotCar(dir.str(), 203, gbrgMosaic(linearColour(40, 24)));
  DatasetOptions options = robotCarOptions(dir);
  const auto ds = openDataset(dir.str(), options);
  ASSERT_EQ(ds->size(), 3u);
  EXPECT_EQ(ds->frame(0).file_number, 200);
  EXPECT_DOUBLE_EQ(ds->frame(0).timestamp, 0.0);
}

TEST(RobotCarDataset, AcceptsAlreadyProcessedImages) {
  TempDir dir;
  const cv::Mat bgr = colourPattern(40, 24);
  makeRobotCar(dir.str(), 2, bgr);
  const cv::Mat grey = greyPattern(32, 16);
  const std::string second = dir / ("stereo/centre/" + std::to_string(1418381798076682LL + 62500) + ".png");
  writeImage(second, grey);
  DatasetOptions options = robotCarOptions(dir);
  options.skip_frames = 0;
  const auto ds = openDataset(dir.str(), options);
  EXPECT_TRUE(sameImage(ds->frame(0).color, bgr(cv::Rect(4, 4, 32, 16))));  // only cropped
  const DatasetFrame f1 = ds->frame(1);
  EXPECT_TRUE(f1.color.empty());  // grey at the crop size: as is
  EXPECT_TRUE(sameImage(f1.image, grey));
}

TEST(RobotCarDataset, UndistortionSamplesTheDistortedPixel) {
  // Raw Bayer and already demosaiced (SDK) images alike: the camera says "no distortion", so
  // an image left distorted would be wrong without a word.
  const cv::Mat truth = linearColour(40, 24);
  for (const bool raw : {true, false}) {
    SCOPED_TRACE(raw ? "raw Bayer" : "demosaiced");
    TempDir dir;
    makeRobotCar(dir.str(), 1, raw ? gbrgMosaic(truth) : truth);
    DatasetOptions options = robotCarOptions(dir, 40, -0.5);
    options.skip_frames = 0;
    options.undistort = true;
    const auto ds = openDataset(dir.str(), options);
    EXPECT_TRUE(ds->camera().distortion().isZero());  // the images are undistorted now
    const cv::Mat out = ds->frame(0).color;
    const PinholeCamera distorted(32, 16, 40, 40, 16, 8, {-0.5, 0, 0, 0, 0});
    // Output pixel (u, v) shows the raw image at the distorted position (+ crop offset 4, 4);
    // the raw colour is linear, so its value there is known in closed form. Away from the centre
    // the distortion moves the sampled pixel by about a pixel or more (2 grey levels), so an
    // image left distorted fails the 1-level bound.
    for (auto [u, v] : {std::pair{1, 1}, std::pair{30, 14}, std::pair{16, 8}, std::pair{1, 14},
                        std::pair{30, 1}}) {
      const auto px = distorted.projectUnitPlane({(u - 16.0) / 40.0, (v - 8.0) / 40.0});
      if (u != 16) {
        EXPECT_GT(std::hypot(px.x() - u, px.y() - v), 0.9) << u << "," << v;
      }
      const double x = px.x() + 4, y = px.y() + 4;
      const cv::Vec3b got = out.at<cv::Vec3b>(v, u);
      EXPECT_NEAR(got[0], 2 * x + 10, 1.01) << u << "," << v;
      EXPECT_NEAR(got[1], 3 * y + 20, 1.01) << u << "," << v;
      EXPECT_NEAR(got[2], x + y + 60, 1.01) << u << "," << v;
    }
  }
  // An image already cropped to the camera size cannot be undistorted: refused, by name.
  TempDir dir;
  makeRobotCar(dir.str(), 1, truth(cv::Rect(4, 4, 32, 16)).clone());
  DatasetOptions options = robotCarOptions(dir, 40, -0.5);
  options.skip_frames = 0;
  options.undistort = true;
  EXPECT_INPUT_ERROR_MENTIONS(openDataset(dir.str(), options)->frame(0), "full-size image");
}

TEST(RobotCarDataset, GroundTruthByTimeAndByOrder) {
  TempDir dir;
  makeRobotCar(dir.str(), 4, gbrgMosaic(linearColour(40, 24)));
  writeText(dir / "cam.yaml", cameraYaml(32, 16, 50, 16, 8));
  // Timestamped KITTI, times relative to the first kept frame, with jitter; the third frame
  // (0.125 s) has no pose within 0.02 s.
  writeText(dir / "gt_time.txt", "0.001 1 0 0 10 0 1 0 0 0 0 1 0\n"
                                 "0.070 1 0 0 11 0 1 0 0 0 0 1 0\n"
                                 "0.160 1 0 0 12 0 1 0 0 0 0 1 0\n");
  DatasetOptions options;
  options.camera_yaml = dir / "cam.yaml";
  options.crop_width = 32;
  options.crop_height = 16;
  options.skip_frames = 1;
  options.ground_truth = dir / "gt_time.txt";
  auto ds = openDataset(dir.str(), options);
  ASSERT_EQ(ds->size(), 3u);
  EXPECT_NEAR(ds->frame(0).T_world_cam_gt->translation().x(), 10, 1e-12);
  EXPECT_NEAR(ds->frame(1).T_world_cam_gt->translation().x(), 11, 1e-12);
  EXPECT_FALSE(ds->frame(2).T_world_cam_gt.has_value());
  ASSERT_EQ(ds->groundTruth()->size(), 2u);

  writeText(dir / "gt_order.txt", kittiPose(20, 0, 0) + kittiPose(21, 0, 0) + kittiPose(22, 0, 0));
  options.ground_truth = dir / "gt_order.txt";
  ds = openDataset(dir.str(), options);
  EXPECT_NEAR(ds->frame(2).T_world_cam_gt->translation().x(), 22, 1e-12);
}

TEST(RobotCarDataset, RealGroundTruthFileAssociatesByTime) {
  const std::string gt = kDataDir + "/robotcar_gt/00.txt";
  if (!fs::exists(gt)) GTEST_SKIP() << "reference data not found at " << kDataDir;
  TempDir dir;
  // The first three poses of 00.txt are at 0, 0.062491, 0.124983 s.
  const cv::Mat raw = gbrgMosaic(linearColour(40, 24));
  std::string text;
  for (long long t : {1000000LL, 1062491LL, 1124983LL}) {
    text += std::to_string(t) + " 0\n";
    writeImage(dir / ("stereo/centre/" + std::to_string(t) + ".png"), raw);
  }
  writeText(dir / "stereo.timestamps", text);
  DatasetOptions options = robotCarOptions(dir);
  options.skip_frames = 0;
  options.ground_truth = gt;
  const auto ds = openDataset(dir.str(), options);
  const auto t1 = ds->frame(1).T_world_cam_gt;
  ASSERT_TRUE(t1.has_value());
  EXPECT_NEAR(t1->translation().x(), 0.001305981, 1e-12);
  EXPECT_NEAR(t1->translation().y(), -0.003441863, 1e-12);
  EXPECT_NEAR(t1->translation().z(), 0.02513343, 1e-12);
  EXPECT_NEAR(ds->frame(2).T_world_cam_gt->translation().z(), 0.051660752536, 1e-12);
}

TEST(RobotCarDataset, CameraYamlIsRequiredAndMustHaveTheCropSize) {
  TempDir dir;
  makeRobotCar(dir.str(), 2, gbrgMosaic(linearColour(40, 24)));
  DatasetOptions options;
  options.skip_frames = 0;
  EXPECT_INPUT_ERROR_MENTIONS(openDataset(dir.str(), options), "camera_yaml");
  writeText(dir / "cam.yaml", cameraYaml(32, 16, 50, 16, 8));
  options.camera_yaml = dir / "cam.yaml";  // default crop 1248x376 differs
  const std::string msg = inputErrorOf([&] { openDataset(dir.str(), options); });
  EXPECT_NE(msg.find("cam.yaml"), std::string::npos) << msg;
  EXPECT_NE(msg.find("1248x376"), std::string::npos) << msg;
}

TEST(RobotCarDataset, ImageSmallerThanCropIsAnError) {
  TempDir dir;
  makeRobotCar(dir.str(), 1, gbrgMosaic(linearColour(30, 24)));
  DatasetOptions options = robotCarOptions(dir);
  options.skip_frames = 0;
  const auto ds = openDataset(dir.str(), options);
  EXPECT_INPUT_ERROR_MENTIONS(ds->frame(0), "1418381798076682.png");
}

// ---------------------------------------------------------------------------------------------
// TUM RGB-D

TEST(TumDataset, ReadsRgbListAndAssociatesGroundTruthByNearestTime) {
  TempDir dir;
  writeText(dir / "rgb.txt",
            "# color images\n# file: 'rgbd_dataset_freiburg1_xyz.bag'\n# timestamp filename\n"
            "1305031102.175304 rgb/1305031102.175304.png\n"
            "1305031102.211214 rgb/1305031102.211214.png\n"
            "1305031109.000000 rgb/1305031109.000000.png\n");
  for (const char* n : {"1305031102.175304", "1305031102.211214", "1305031109.000000"})
    writeImage(dir / ("rgb/" + std::string(n) + ".png"), colourPattern(40, 30));
  writeText(dir / "groundtruth.txt",
            "# ground truth trajectory\n# timestamp tx ty tz qx qy qz qw\n"
            "1305031102.1650 1.0 2.0 3.0 0 0 0 1\n"
            "1305031102.1750 1.1 2.0 3.0 0 0 0 1\n"
            "1305031102.2050 1.2 2.0 3.0 0 0 0 1\n"
            "1305031102.2150 1.3 2.0 3.0 0 0 0 1\n");
  writeText(dir / "cam.yaml", cameraYaml(40, 30, 517.3, 20, 15));
  DatasetOptions options;
  options.camera_yaml = dir / "cam.yaml";
  const auto ds = openDataset(dir.str(), options);
  EXPECT_EQ(ds->name().rfind("TUM RGB-D", 0), 0u) << ds->name();
  ASSERT_EQ(ds->size(), 3u);
  const DatasetFrame f0 = ds->frame(0);
  EXPECT_DOUBLE_EQ(f0.timestamp, 1305031102.175304);
  EXPECT_TRUE(sameImage(f0.color, colourPattern(40, 30)));
  EXPECT_NEAR(f0.T_world_cam_gt->translation().x(), 1.1, 1e-12);
  EXPECT_NEAR(ds->frame(1).T_world_cam_gt->translation().x(), 1.3, 1e-12);  // 3.8 ms vs 6.2 ms
  EXPECT_FALSE(ds->frame(2).T_world_cam_gt.has_value());  // 7 s from any pose
  EXPECT_EQ(ds->groundTruth()->size(), 2u);
}

TEST(TumDataset, CameraYamlIsRequired) {
  TempDir dir;
  writeText(dir / "rgb.txt", "1.0 rgb/a.png\n");
  writeImage(dir / "rgb/a.png", colourPattern(40, 30));
  const std::string msg = inputErrorOf([&] { openDataset(dir.str()); });
  EXPECT_NE(msg.find(dir.str()), std::string::npos) << msg;
  EXPECT_NE(msg.find("camera_yaml"), std::string::npos) << msg;
  DatasetOptions options;
  options.camera_yaml = dir / "absent.yaml";
  EXPECT_INPUT_ERROR_MENTIONS(openDataset(dir.str(), options), "absent.yaml");
}

TEST(TumDataset, MalformedRgbLineNamesFileAndLine) {
  TempDir dir;
  writeText(dir / "rgb.txt", "# header\n1.0 rgb/a.png\nabc rgb/b.png\n");
  writeImage(dir / "rgb/a.png", colourPattern(40, 30));
  writeText(dir / "cam.yaml", cameraYaml(40, 30, 517.3, 20, 15));
  DatasetOptions options;
  options.camera_yaml = dir / "cam.yaml";
  EXPECT_INPUT_ERROR_MENTIONS(openDataset(dir.str(), options), "rgb.txt:3");
}

TEST(TumDataset, ARepeatedOrEarlierTimestampNamesItsLine) {
  TempDir dir;
  writeImage(dir / "rgb/a.png", colourPattern(40, 30));
  writeImage(dir / "rgb/b.png", colourPattern(40, 30, 1));
  writeText(dir / "cam.yaml", cameraYaml(40, 30, 517.3, 20, 15));
  DatasetOptions options;
  options.camera_yaml = dir / "cam.yaml";
  writeText(dir / "rgb.txt", "1.5 rgb/a.png\n1.5 rgb/b.png\n");
  EXPECT_INPUT_ERROR_MENTIONS(openDataset(dir.str(), options), "rgb.txt:2: timestamp");
  writeText(dir / "rgb.txt", "# a list sorted the wrong way\n2.0 rgb/b.png\n1.0 rgb/a.png\n");
  EXPECT_INPUT_ERROR_MENTIONS(openDataset(dir.str(), options), "rgb.txt:3: timestamp");
}

// ---------------------------------------------------------------------------------------------
// EuRoC

TEST(EurocDataset, ReadsSensorYamlImagesAndBodyGroundTruth) {
  TempDir dir;
  const std::string cam0 = dir / "mav0/cam0";
  writeText(cam0 + "/sensor.yaml",
            "%YAML:1.0\n---\n# General sensor definitions.\nsensor_type: camera\n"
            "comment: VI-Sensor cam0 (MT9M034)\n\n# Sensor extrinsics wrt. the body-frame.\n"
            "T_BS:\n  cols: 4\n  rows: 4\n  data: [0.0148655429818, -0.999880929698, 0.00414029679422, -0.0216401454975,\n"
            "         0.999557249008, 0.0149672133247, 0.025715529948, -0.064676986768,\n"
            "        -0.0257744366974, 0.00375618835797, 0.999660727178, 0.00981073058949,\n"
            "         0.0, 0.0, 0.0, 1.0]\n\n# Camera specific definitions.\nrate_hz: 20\n"
            "resolution: [752, 480]\ncamera_model: pinhole\n"
            "intrinsics: [458.654, 457.296, 367.215, 248.375] #fu, fv, cu, cv\n"
            "distortion_model: radial-tangential\n"
            "distortion_coefficients: [-0.28340811, 0.07395907, 0.00019359, 1.76187114e-05]\n");
  writeText(cam0 + "/data.csv",
            "#timestamp [ns],filename\n"
            "1403636579763555584,1403636579763555584.png\n"
            "1403636579813555456,1403636579813555456.png\n");
  writeImage(cam0 + "/data/1403636579763555584.png", greyPattern(752, 480, 0));
  writeImage(cam0 + "/data/1403636579813555456.png", greyPattern(752, 480, 1));
  writeText(dir / "mav0/state_groundtruth_estimate0/data.csv",
            "#timestamp, p_RS_R_x [m], p_RS_R_y [m], p_RS_R_z [m], q_RS_w [], q_RS_x [], q_RS_y [], q_RS_z []\n"
            "1403636579758555392,4.688319,-1.786938,0.783338,0.534108,-0.153029,-0.827383,-0.082152\n"
            "1403636579813555456,4.688177,-1.786770,0.787350,0.534640,-0.153326,-0.826976,-0.082310\n");
  const auto ds = openDataset(dir.str());
  EXPECT_EQ(ds->name().rfind("EuRoC", 0), 0u) << ds->name();
  ASSERT_EQ(ds->size(), 2u);
  EXPECT_EQ(ds->camera().width(), 752);
  EXPECT_EQ(ds->camera().height(), 480);
  EXPECT_DOUBLE_EQ(ds->camera().fx(), 458.654);
  EXPECT_DOUBLE_EQ(ds->camera().fy(), 457.296);
  EXPECT_DOUBLE_EQ(ds->camera().cx(), 367.215);
  EXPECT_DOUBLE_EQ(ds->camera().cy(), 248.375);
  EXPECT_DOUBLE_EQ(ds->camera().distortion().k1, -0.28340811);
  EXPECT_DOUBLE_EQ(ds->camera().distortion().k2, 0.07395907);
  EXPECT_DOUBLE_EQ(ds->camera().distortion().p1, 0.00019359);
  EXPECT_DOUBLE_EQ(ds->camera().distortion().p2, 1.76187114e-05);
  const DatasetFrame f1 = ds->frame(1);
  EXPECT_NEAR(f1.timestamp, 1403636579.813555456, 1e-6);
  EXPECT_TRUE(sameImage(f1.image, greyPattern(752, 480, 1)));
  EXPECT_TRUE(f1.color.empty());
  EXPECT_NEAR(ds->frame(0).T_world_cam_gt->translation().z(), 0.783338, 1e-12);  // 5 ms off
  EXPECT_NEAR(f1.T_world_cam_gt->translation().z(), 0.787350, 1e-12);
}

TEST(EurocDataset, BadSensorYamlNamesTheFileAndKey) {
  TempDir dir;
  const std::string cam0 = dir / "mav0/cam0";
  writeText(cam0 + "/sensor.yaml", "%YAML:1.0\n---\nresolution: [40, 30]\ncamera_model: pinhole\n");
  writeText(cam0 + "/data.csv", "#timestamp [ns],filename\n1,1.png\n");
  writeImage(cam0 + "/data/1.png", greyPattern(40, 30));
  const std::string msg = inputErrorOf([&] { openDataset(dir.str()); });
  EXPECT_NE(msg.find("sensor.yaml"), std::string::npos) << msg;
  EXPECT_NE(msg.find("intrinsics"), std::string::npos) << msg;
  // A key twice: yaml-cpp read the first and the second was lost without a word.
  writeText(cam0 + "/sensor.yaml", "%YAML:1.0\n---\nresolution: [40, 30]\ncamera_model: pinhole\n"
                                   "intrinsics: [50, 50, 20, 15]\nintrinsics: [60, 60, 20, 15]\n");
  EXPECT_INPUT_ERROR_MENTIONS(openDataset(dir.str()), "sensor.yaml: intrinsics: expected one value (the key appears twice)");
}

TEST(EurocDataset, ATimestampOutOfOrderNamesItsLine) {
  TempDir dir;
  const std::string cam0 = dir / "mav0/cam0";
  writeText(cam0 + "/sensor.yaml", "%YAML:1.0\n---\nresolution: [40, 30]\ncamera_model: pinhole\n"
                                   "intrinsics: [50, 50, 20, 15]\n");
  writeText(cam0 + "/data.csv", "#timestamp [ns],filename\n2,2.png\n1,1.png\n");
  writeImage(cam0 + "/data/1.png", greyPattern(40, 30));
  writeImage(cam0 + "/data/2.png", greyPattern(40, 30, 1));
  EXPECT_INPUT_ERROR_MENTIONS(openDataset(dir.str()), "data.csv:3: timestamp");
}

// ---------------------------------------------------------------------------------------------
// Image folder

TEST(FolderDataset, SortsImagesByNameWithDefaultTimes) {
  TempDir dir;
  writeImage(dir / "img_002.png", greyPattern(40, 30, 2));
  writeImage(dir / "img_001.pgm", greyPattern(40, 30, 1));
  writeImage(dir / "img_003.PNG", colourPattern(40, 30, 3));
  writeText(dir / "notes.txt", "not an image\n");
  writeImage(dir / ".img_000.png", greyPattern(40, 30, 4));  // hidden: an editor's, not a frame
  writeText(dir / "cam.yaml", cameraYaml(40, 30, 100, 20, 15));
  DatasetOptions options;
  options.camera_yaml = dir / "cam.yaml";
  const auto ds = openDataset(dir.str(), options);
  EXPECT_EQ(ds->name().rfind("image folder", 0), 0u) << ds->name();
  ASSERT_EQ(ds->size(), 3u);
  EXPECT_TRUE(sameImage(ds->frame(0).image, greyPattern(40, 30, 1)));
  EXPECT_TRUE(sameImage(ds->frame(1).image, greyPattern(40, 30, 2)));
  EXPECT_TRUE(ds->frame(1).color.empty());
  EXPECT_TRUE(sameImage(ds->frame(2).color, colourPattern(40, 30, 3)));
  EXPECT_DOUBLE_EQ(ds->frame(0).timestamp, 0.0);
  EXPECT_DOUBLE_EQ(ds->frame(2).timestamp, 0.2);
  EXPECT_FALSE(ds->groundTruth().has_value());

  writeText(dir / "times.txt", "10.5\n10.75\n11.0\n");
  const auto timed = openDataset(dir.str(), options);
  EXPECT_DOUBLE_EQ(timed->frame(1).timestamp, 10.75);
}

TEST(FolderDataset, UnpaddedFrameNumbersKeepTheirOrder) {
  // 1, 2, ..., 12 without leading zeros: as strings 10, 11 and 12 would come before 2.
  TempDir dir;
  for (int i = 1; i <= 12; ++i) writeImage(dir / ("frame" + std::to_string(i) + ".png"), greyPattern(40, 30, i));
  writeText(dir / "cam.yaml", cameraYaml(40, 30, 100, 20, 15));
  DatasetOptions options;
  options.format = DatasetFormat::Folder;
  options.camera_yaml = dir / "cam.yaml";
  const auto ds = openDataset(dir.str(), options);
  ASSERT_EQ(ds->size(), 12u);
  for (int i = 0; i < 12; ++i) EXPECT_TRUE(sameImage(ds->frame(size_t(i)).image, greyPattern(40, 30, i + 1))) << i;
}

TEST(FolderDataset, DepthDirAndGroundTruthOptions) {
  TempDir dir;
  writeImage(dir / "f0.png", greyPattern(40, 30, 0));
  writeImage(dir / "f1.png", greyPattern(40, 30, 1));
  writeText(dir / "cam.yaml", cameraYaml(40, 30, 100, 20, 15));
  fs::create_directories(dir / "d");
  writeNpy(dir / "d/depth_1.npy", cv::Mat(30, 40, CV_32FC1, cv::Scalar(3.25f)));
  writeText(dir / "gt.txt", kittiPose(0, 0, 0) + kittiPose(0, 0, 1.5));
  DatasetOptions options;
  options.format = DatasetFormat::Folder;
  options.camera_yaml = dir / "cam.yaml";
  options.depth_dir = dir / "d";
  options.ground_truth = dir / "gt.txt";
  const auto ds = openDataset(dir.str(), options);
  ASSERT_EQ(ds->size(), 2u);
  EXPECT_TRUE(ds->frame(0).depth.empty());
  EXPECT_FLOAT_EQ(ds->frame(1).depth.at<float>(29, 39), 3.25f);
  EXPECT_NEAR(ds->frame(1).T_world_cam_gt->translation().z(), 1.5, 1e-12);
}

TEST(FolderDataset, CameraYamlIsRequired) {
  TempDir dir;
  writeImage(dir / "a.png", greyPattern(40, 30));
  EXPECT_INPUT_ERROR_MENTIONS(openDataset(dir.str()), "camera_yaml");
}

TEST(FolderDataset, FolderWithoutImagesIsAnError) {
  TempDir dir;
  writeText(dir / "readme.md", "x");
  EXPECT_INPUT_ERROR_MENTIONS(openDataset(dir.str()), dir.str());
}

// ---------------------------------------------------------------------------------------------
// Depth maps

TEST(DepthMapIo, NpyFloat32RoundTripWithNoDepthAsNaN) {
  TempDir dir;
  cv::Mat depth(3, 4, CV_32FC1);
  for (int r = 0; r < 3; ++r)
    for (int c = 0; c < 4; ++c) depth.at<float>(r, c) = 1.0f + static_cast<float>(r * 4 + c) * 0.5f;
  depth.at<float>(0, 1) = 0.0f;
  depth.at<float>(1, 2) = -2.0f;
  depth.at<float>(2, 3) = std::numeric_limits<float>::infinity();
  depth.at<float>(2, 0) = std::numeric_limits<float>::quiet_NaN();
  writeNpy(dir / "d.npy", depth);
  // numpy's layout: the header (magic to '\n') is a multiple of 64 bytes.
  EXPECT_EQ((fs::file_size(dir / "d.npy") - 3 * 4 * 4) % 64, 0u);
  const cv::Mat got = readNpy(dir / "d.npy");
  ASSERT_EQ(got.type(), CV_32FC1);
  ASSERT_EQ(got.size(), cv::Size(4, 3));
  for (int r = 0; r < 3; ++r)
    for (int c = 0; c < 4; ++c) {
      const float v = depth.at<float>(r, c);
      if (std::isfinite(v) && v > 0) EXPECT_FLOAT_EQ(got.at<float>(r, c), v);
      else EXPECT_TRUE(std::isnan(got.at<float>(r, c))) << r << "," << c;
    }
}

TEST(DepthMapIo, AFullDiskIsAnErrorNotAShortFile) {
  // /dev/full takes the open and fails the writes with ENOSPC, which a stream sees only when it
  // flushes: the last buffer, flushed at close, must be checked too (a 4x4 map fits in it).
  if (!std::filesystem::exists("/dev/full")) GTEST_SKIP() << "no /dev/full on this machine";
  const cv::Mat depth(4, 4, CV_32FC1, cv::Scalar(7.5f));
  EXPECT_INPUT_ERROR_MENTIONS(cnnsvo::io::writeNpy("/dev/full", depth), "/dev/full");
  cv::Mat image(4, 4, CV_8UC1, cv::Scalar(100));
  EXPECT_INPUT_ERROR_MENTIONS(cnnsvo::io::writePng("/dev/full", image), "/dev/full");
}

TEST(InputFiles, AMessageQuotingControlCharactersStaysOneWholeLine) {
  // A NUL byte quoted from a broken file cut the printed message at it; a line break split it.
  using namespace std::string_literals;
  const cnnsvo::InputError e("poses.txt:3"s, "column 2"s, "a number, found 'a\0b\nc\x7f'"s);
  EXPECT_EQ(std::string(e.what()), "poses.txt:3: column 2: expected a number, found 'a\\x00b\\x0ac\\x7f'");
  const cnnsvo::InputError utf8("dir with spac\xc3\xa9/calib.txt", "P0:", "12 numbers");
  EXPECT_EQ(std::string(utf8.what()), "dir with spac\xc3\xa9/calib.txt: P0:: expected 12 numbers") << "UTF-8 kept";
}

TEST(InputFiles, AFolderWhereAFileBelongsIsRefusedByName) {
  // A stream opens a folder and its first read throws "basic_filebuf::underflow ... Is a
  // directory", which names no file: each reader refuses the folder itself.
  TempDir dir;
  const std::string folder = dir / "not_a_file";
  std::filesystem::create_directories(folder);
  for (const auto& read : std::vector<std::function<void()>>{
           [&] { loadCameraYaml(folder); }, [&] { loadKittiCalib(folder, 0, 1241, 376); },
           [&] { readNpy(folder); }, [&] { readTrajectory(folder, TrajectoryFormat::Kitti); }}) {
    const std::string message = inputErrorOf(read);
    EXPECT_EQ(message.rfind(folder + ": expected a readable ", 0), 0u) << message;
    EXPECT_NE(message.find("found a folder"), std::string::npos) << message;
  }
}

TEST(DepthMapIo, AFailedPngWriteLeavesTheEarlierFileAsItWas) {
  // Files limited to 4 KiB (SIGXFSZ ignored, so writes fail with EFBIG as on a full disk): the
  // plot a run would write over its earlier one. The earlier file stays whole, no temporary
  // file is left, and a PNG that fits still replaces it.
  TempDir dir;
  const std::filesystem::path plot = dir / "plot.png";
  { std::ofstream(plot) << "the earlier plot\n"; }
  cv::Mat noise(256, 256, CV_8UC1);
  cv::randu(noise, 0, 255);  // incompressible: about 64 KiB of PNG
  rlimit before{};
  ASSERT_EQ(getrlimit(RLIMIT_FSIZE, &before), 0);
  rlimit limited = before;
  limited.rlim_cur = 4096;
  const auto old_handler = std::signal(SIGXFSZ, SIG_IGN);
  ASSERT_EQ(setrlimit(RLIMIT_FSIZE, &limited), 0);
  std::string error;
  try {
    cnnsvo::io::writePng(plot.string(), noise, "plot");
  } catch (const cnnsvo::InputError& e) {
    error = e.what();
  }
  setrlimit(RLIMIT_FSIZE, &before);
  std::signal(SIGXFSZ, old_handler);
  EXPECT_NE(error.find(plot.string()), std::string::npos) << error;
  std::ifstream in(plot);
  std::string text;
  std::getline(in, text);
  EXPECT_EQ(text, "the earlier plot");
  EXPECT_EQ(std::distance(std::filesystem::directory_iterator(dir.path()), {}), 1) << "no temporary file left";
  cnnsvo::io::writePng(plot.string(), noise, "plot");
  const cv::Mat back = cv::imread(plot.string(), cv::IMREAD_UNCHANGED);
  ASSERT_FALSE(back.empty());
  EXPECT_EQ(cv::norm(back, noise, cv::NORM_INF), 0.0);
}

TEST(DepthMapIo, NpyFloat64AndVersion2AreRead) {
  TempDir dir;
  const std::vector<double> v = {1.25, 0.0, 3.5, std::numeric_limits<double>::quiet_NaN(), 7.0, 1e-3};
  writeRawNpy(dir / "d8.npy", "{'descr': '<f8', 'fortran_order': False, 'shape': (2, 3), }", rawBytes(v));
  cv::Mat got = readNpy(dir / "d8.npy");
  ASSERT_EQ(got.type(), CV_32FC1);
  ASSERT_EQ(got.size(), cv::Size(3, 2));
  EXPECT_FLOAT_EQ(got.at<float>(0, 0), 1.25f);
  EXPECT_TRUE(std::isnan(got.at<float>(0, 1)));
  EXPECT_FLOAT_EQ(got.at<float>(0, 2), 3.5f);
  EXPECT_TRUE(std::isnan(got.at<float>(1, 0)));
  EXPECT_FLOAT_EQ(got.at<float>(1, 1), 7.0f);
  EXPECT_FLOAT_EQ(got.at<float>(1, 2), 1e-3f);

  const std::vector<float> f = {2.0f, 4.0f};
  writeRawNpy(dir / "v2.npy", "{'descr': '<f4', 'fortran_order': False, 'shape': (1, 2), }", rawBytes(f), 2);
  got = readNpy(dir / "v2.npy");
  ASSERT_EQ(got.size(), cv::Size(2, 1));
  EXPECT_FLOAT_EQ(got.at<float>(0, 1), 4.0f);
}

TEST(DepthMapIo, TruncatedNpyIsAnError) {
  TempDir dir;
  writeNpy(dir / "t.npy", cv::Mat(10, 10, CV_32FC1, cv::Scalar(1.0f)));
  fs::resize_file(dir / "t.npy", fs::file_size(dir / "t.npy") - 4);
  const std::string msg = inputErrorOf([&] { readNpy(dir / "t.npy"); });
  EXPECT_NE(msg.find("t.npy"), std::string::npos) << msg;
  EXPECT_NE(msg.find("truncated"), std::string::npos) << msg;
  fs::resize_file(dir / "t.npy", 30);  // inside the header
  EXPECT_INPUT_ERROR_MENTIONS(readNpy(dir / "t.npy"), "t.npy");
  // Shapes no file could hold: a 23-digit dimension (std::stoll threw out_of_range), and one
  // whose byte count would wrap.
  const std::vector<float> four = {1, 2, 3, 4};
  writeRawNpy(dir / "huge.npy", "{'descr': '<f4', 'fortran_order': False, 'shape': (99999999999999999999999, 2), }",
              rawBytes(four));
  EXPECT_NE(inputErrorOf([&] { readNpy(dir / "huge.npy"); }).find("18 digits"), std::string::npos);
  writeRawNpy(dir / "wrap.npy", "{'descr': '<f8', 'fortran_order': False, 'shape': (2147483647, 2147483647), }",
              rawBytes(four));
  EXPECT_NE(inputErrorOf([&] { readNpy(dir / "wrap.npy"); }).find("fit in the file"), std::string::npos);
}

TEST(DepthMapIo, WrongDtypeOrLayoutIsAnError) {
  TempDir dir;
  const std::vector<int32_t> ints = {1, 2, 3, 4};
  writeRawNpy(dir / "i4.npy", "{'descr': '<i4', 'fortran_order': False, 'shape': (2, 2), }", rawBytes(ints));
  std::string msg = inputErrorOf([&] { readNpy(dir / "i4.npy"); });
  EXPECT_NE(msg.find("i4.npy"), std::string::npos) << msg;
  EXPECT_NE(msg.find("<i4"), std::string::npos) << msg;
  const std::vector<float> f = {1, 2, 3, 4};
  writeRawNpy(dir / "be.npy", "{'descr': '>f4', 'fortran_order': False, 'shape': (2, 2), }", rawBytes(f));
  EXPECT_INPUT_ERROR_MENTIONS(readNpy(dir / "be.npy"), "be.npy");
  writeRawNpy(dir / "fo.npy", "{'descr': '<f4', 'fortran_order': True, 'shape': (2, 2), }", rawBytes(f));
  EXPECT_INPUT_ERROR_MENTIONS(readNpy(dir / "fo.npy"), "fortran_order");
  writeRawNpy(dir / "3d.npy", "{'descr': '<f4', 'fortran_order': False, 'shape': (1, 2, 2), }", rawBytes(f));
  EXPECT_INPUT_ERROR_MENTIONS(readNpy(dir / "3d.npy"), "shape");
  writeText(dir / "text.npy", "not numpy at all");
  EXPECT_INPUT_ERROR_MENTIONS(readNpy(dir / "text.npy"), "text.npy");
  EXPECT_INPUT_ERROR_MENTIONS(readNpy(dir / "absent.npy"), "absent.npy");
}

TEST(DepthMapIo, PngIsValueOver256WithZeroAsNaN) {
  TempDir dir;
  cv::Mat raw(2, 3, CV_16UC1);
  raw.at<uint16_t>(0, 0) = 256;
  raw.at<uint16_t>(0, 1) = 0;
  raw.at<uint16_t>(0, 2) = 65535;
  raw.at<uint16_t>(1, 0) = 1;
  raw.at<uint16_t>(1, 1) = 2560;
  raw.at<uint16_t>(1, 2) = 384;
  writeImage(dir / "000004.png", raw);
  const PinholeCamera camera(3, 2, 10, 10, 1.5, 1);
  const auto depth = readDepthMap(dir.str(), 4, camera);
  ASSERT_TRUE(depth.has_value());
  ASSERT_EQ(depth->type(), CV_32FC1);
  EXPECT_FLOAT_EQ(depth->at<float>(0, 0), 1.0f);
  EXPECT_TRUE(std::isnan(depth->at<float>(0, 1)));
  EXPECT_FLOAT_EQ(depth->at<float>(0, 2), 65535.0f / 256.0f);
  EXPECT_FLOAT_EQ(depth->at<float>(1, 0), 1.0f / 256.0f);
  EXPECT_FLOAT_EQ(depth->at<float>(1, 1), 10.0f);
  EXPECT_FLOAT_EQ(depth->at<float>(1, 2), 1.5f);
  EXPECT_FALSE(readDepthMap(dir.str(), 5, camera).has_value());
  writeImage(dir / "000006.png", greyPattern(3, 2));  // 8-bit: not a depth PNG
  EXPECT_INPUT_ERROR_MENTIONS(readDepthMap(dir.str(), 6, camera), "000006.png");
}

TEST(DepthMapIo, APriorWithoutOneValidDepthIsAnErrorNamingTheFileGroundTruthMayBeEmpty) {
  TempDir dir;
  const PinholeCamera camera(3, 2, 10, 10, 1.5, 1);
  cv::Mat none(2, 3, CV_32FC1, cv::Scalar(std::numeric_limits<float>::quiet_NaN()));
  none.at<float>(0, 0) = 0.0f;
  none.at<float>(1, 2) = -std::numeric_limits<float>::infinity();
  writeNpy(dir / "depth_0.npy", none);
  writeImage(dir / "000001.png", cv::Mat(2, 3, CV_16UC1, cv::Scalar(0)));
  for (const char* file : {"depth_0.npy", "000001.png"}) {
    const int number = std::string(file) == "depth_0.npy" ? 0 : 1;
    const std::string msg =
        inputErrorOf([&] { readDepthMap(dir.str(), number, camera, DepthMapRole::Prior); });
    EXPECT_NE(msg.find(file), std::string::npos) << msg;
    EXPECT_NE(msg.find("depth values"), std::string::npos) << msg;
    EXPECT_NE(msg.find("6 pixels"), std::string::npos) << msg;
    const auto gt = readDepthMap(dir.str(), number, camera, DepthMapRole::GroundTruth);
    ASSERT_TRUE(gt.has_value());
    EXPECT_EQ(cv::countNonZero(*gt > 0), 0);
  }
  none.at<float>(1, 1) = 7.5f;  // one valid pixel is a usable (sparse) prior
  writeNpy(dir / "depth_0.npy", none);
  EXPECT_FLOAT_EQ(readDepthMap(dir.str(), 0, camera, DepthMapRole::Prior)->at<float>(1, 1), 7.5f);
  // Depths no camera sees (1e30 m: a broken file, which ran to a map at a scale of 1e-29) are
  // refused for a prior; a few far pixels (the sky at 1e6 m) are not.
  cv::Mat far(2, 3, CV_32FC1, cv::Scalar(1e30f));
  writeNpy(dir / "depth_2.npy", far);
  const std::string msg = inputErrorOf([&] { readDepthMap(dir.str(), 2, camera, DepthMapRole::Prior); });
  EXPECT_NE(msg.find("depth_2.npy: depth values: expected depths in metres for a depth prior (median at most 100 km, found 1e+30 m)"),
            std::string::npos) << msg;
  far.rowRange(0, 1).setTo(12.0f);
  far.at<float>(1, 0) = 20.0f;
  writeNpy(dir / "depth_3.npy", far);
  EXPECT_FLOAT_EQ(readDepthMap(dir.str(), 3, camera, DepthMapRole::Prior)->at<float>(1, 0), 20.0f);
}

TEST(DepthMapIo, NpyIsPreferredOverPngAndNumberIsNotPadded) {
  TempDir dir;
  const PinholeCamera camera(3, 2, 10, 10, 1.5, 1);
  writeNpy(dir / "depth_12.npy", cv::Mat(2, 3, CV_32FC1, cv::Scalar(4.0f)));
  writeImage(dir / "000012.png", cv::Mat(2, 3, CV_16UC1, cv::Scalar(256)));
  EXPECT_FLOAT_EQ(readDepthMap(dir.str(), 12, camera)->at<float>(1, 1), 4.0f);
}

TEST(DepthMapIo, WiderMapIsCroppedOtherSizesAreErrors) {
  TempDir dir;
  const PinholeCamera camera(64, 20, 100, 100, 32, 10);
  cv::Mat wide(20, 70, CV_32FC1);
  for (int c = 0; c < 70; ++c) wide.col(c).setTo(static_cast<float>(c + 1));
  writeNpy(dir / "depth_0.npy", wide);
  const auto cropped = readDepthMap(dir.str(), 0, camera);
  ASSERT_EQ(cropped->size(), cv::Size(64, 20));
  EXPECT_FLOAT_EQ(cropped->at<float>(3, 0), 1.0f);
  EXPECT_FLOAT_EQ(cropped->at<float>(3, 63), 64.0f);
  writeNpy(dir / "depth_1.npy", cv::Mat(19, 64, CV_32FC1, cv::Scalar(1.0f)));
  const std::string msg = inputErrorOf([&] { readDepthMap(dir.str(), 1, camera); });
  EXPECT_NE(msg.find("depth_1.npy"), std::string::npos) << msg;
  EXPECT_NE(msg.find("depth size"), std::string::npos) << msg;
  EXPECT_NE(msg.find("64x20"), std::string::npos) << msg;
}

// ---------------------------------------------------------------------------------------------
// Real files in CNNSVO_DATA_DIR

TEST(ReferenceData, KittiImageIsCroppedToTheCameraWidth) {
  const std::string image_path = kDataDir + "/images/kitti06-12.png";
  const std::string yaml = kDataDir + "/calib/camera_kitti04-12.yaml";
  if (!fs::exists(image_path) || !fs::exists(yaml))
    GTEST_SKIP() << "reference data not found at " << kDataDir;
  const PinholeCamera camera = loadCameraYaml(yaml);
  const cv::Mat image = readImage(image_path, false);
  ASSERT_EQ(image.cols, 1226);
  ASSERT_EQ(image.rows, 370);
  const cv::Mat fitted = fitImageToCamera(image, camera, image_path);
  ASSERT_EQ(fitted.cols, 1216);
  ASSERT_EQ(fitted.rows, 370);
  EXPECT_TRUE(sameImage(fitted, image(cv::Rect(0, 0, 1216, 370))));
}

TEST(ReferenceData, CameraYamlsLoad) {
  const std::string calib = kDataDir + "/calib";
  if (!fs::exists(calib)) GTEST_SKIP() << "reference data not found at " << kDataDir;
  struct Expected {
    const char* file;
    int w, h;
    double fx, cx, cy;
  };
  for (const Expected& e : {Expected{"camera_kitti00-02.yaml", 1232, 376, 718.856, 607.1928, 185.2157},
                            Expected{"camera_kitti03.yaml", 1232, 375, 721.5377, 609.5593, 172.854},
                            Expected{"camera_kitti04-12.yaml", 1216, 370, 707.0912, 601.8873, 183.1104},
                            Expected{"camera_oxford_robotcar.yaml", 1248, 376, 964.828979, 627.828979, 192.40799}}) {
    const PinholeCamera cam = loadCameraYaml(calib + "/" + e.file);
    EXPECT_EQ(cam.width(), e.w) << e.file;
    EXPECT_EQ(cam.height(), e.h) << e.file;
    EXPECT_DOUBLE_EQ(cam.fx(), e.fx) << e.file;
    EXPECT_DOUBLE_EQ(cam.fy(), e.fx) << e.file;
    EXPECT_DOUBLE_EQ(cam.cx(), e.cx) << e.file;
    EXPECT_DOUBLE_EQ(cam.cy(), e.cy) << e.file;
    EXPECT_TRUE(cam.distortion().isZero()) << e.file;
  }
}

TEST(ReferenceData, KittiSequenceOfReferenceImagesAndPoses) {
  // Frames 12-14 of KITTI 06 (colour) as a 3-frame sequence with the matching lines 13-15 of
  // kitti_gt/06.txt and 06_times.txt; the camera from camera_kitti04-12.yaml (1216 px).
  const std::string images = kDataDir + "/images";
  const std::string gt = kDataDir + "/kitti_gt/06.txt";
  if (!fs::exists(images) || !fs::exists(gt)) GTEST_SKIP() << "reference data not found at " << kDataDir;
  TempDir dir;
  const std::string seq = dir / "06";
  fs::create_directories(seq + "/image_2");
  for (int i = 0; i < 3; ++i) {
    char name[32];
    std::snprintf(name, sizeof(name), "%06d.png", i);
    fs::copy_file(images + "/kitti06-1" + std::to_string(2 + i) + "-color.png", seq + "/image_2/" + name);
  }
  auto lines = [](const std::string& path, int first, int count) {
    std::ifstream in(path);
    std::string line, out;
    for (int n = 1; std::getline(in, line); ++n)
      if (n >= first && n < first + count) out += line + "\n";
    return out;
  };
  writeText(seq + "/times.txt", lines(kDataDir + "/kitti_gt/06_times.txt", 13, 3));
  writeText(seq + "/poses.txt", lines(gt, 13, 3));
  writeText(seq + "/calib.txt", kCalib);
  DatasetOptions options;
  options.color = true;
  options.camera_yaml = kDataDir + "/calib/camera_kitti04-12.yaml";
  const auto ds = openDataset(seq, options);
  ASSERT_EQ(ds->size(), 3u);
  EXPECT_DOUBLE_EQ(ds->camera().fx(), 707.0912);
  const DatasetFrame f = ds->frame(1);
  EXPECT_DOUBLE_EQ(f.timestamp, 1.350553);
  ASSERT_EQ(f.color.size(), cv::Size(1216, 370));
  const cv::Mat original = cv::imread(images + "/kitti06-13-color.png", cv::IMREAD_COLOR);
  EXPECT_TRUE(sameImage(f.color, original(cv::Rect(0, 0, 1216, 370))));
  ASSERT_TRUE(f.T_world_cam_gt.has_value());
  EXPECT_NEAR(f.T_world_cam_gt->rotation().matrix()(0, 0), 9.999063e-01, 1e-6);
  EXPECT_NEAR(f.T_world_cam_gt->translation().x(), -1.818140e-01, 1e-6);
}
