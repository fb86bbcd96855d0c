// Image pyramid, bilinear sampling and SVO's grid feature detector.
#include <gtest/gtest.h>

#include <filesystem>
#include <map>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>
#include <random>

#include "cnnsvo/image/feature_detection.hpp"

using namespace cnnsvo;
using namespace cnnsvo::image;
namespace fs = std::filesystem;

namespace {
const fs::path kData = CNNSVO_DATA_DIR;

cv::Mat randomImage(int w, int h, unsigned seed) {
  cv::Mat img(h, w, CV_8UC1);
  std::mt19937 rng(seed);
  for (int y = 0; y < h; ++y)
    for (int x = 0; x < w; ++x) img.at<uchar>(y, x) = uchar(rng() % 256);
  return img;
}

cv::Mat fastTestImage() {
  return cv::imread((kData / "images/fast_test1.png").string(), cv::IMREAD_GRAYSCALE);
}
}  // namespace

TEST(ImagePyramid, HalfSampleIsTheTruncatedBoxMean) {
  cv::Mat img = (cv::Mat_<uchar>(2, 5) << 1, 2, 10, 20, 99, 3, 5, 30, 41, 99);
  const cv::Mat half = halfSample(img);
  ASSERT_EQ(half.size(), cv::Size(2, 1));  // odd width: the last column is dropped
  EXPECT_EQ(half.at<uchar>(0, 0), (1 + 2 + 3 + 5) / 4);     // 11 / 4 = 2 (truncated)
  EXPECT_EQ(half.at<uchar>(0, 1), (10 + 20 + 30 + 41) / 4);  // 101 / 4 = 25
}

TEST(ImagePyramid, LevelsHalveAndKeepMeanIntensity) {
  const cv::Mat img = randomImage(1241, 376, 1);
  const ImagePyramid p = buildPyramid(img, 5);
  ASSERT_EQ(p.size(), 5);
  EXPECT_EQ(p[0].data, img.data) << "level 0 is the image itself, not a copy";
  EXPECT_EQ(p[4].size(), cv::Size(1241 / 16, 376 / 16));
  // Truncation loses at most 0.75 grey levels per halving on average.
  EXPECT_NEAR(cv::mean(p[3])[0], cv::mean(img)[0], 3 * 0.75 + 0.2);
  EXPECT_THROW(buildPyramid(cv::Mat(10, 10, CV_8UC3), 2), std::invalid_argument);
  EXPECT_THROW(buildPyramid(cv::Mat(7, 7, CV_8UC1), 5), std::invalid_argument);
}

TEST(Bilinear, KnownAnswers) {
  const cv::Mat img = (cv::Mat_<uchar>(2, 2) << 0, 100, 50, 250);
  EXPECT_FLOAT_EQ(interpolate(img, 0, 0), 0);
  EXPECT_FLOAT_EQ(interpolate(img, 0.5, 0), 50);
  EXPECT_FLOAT_EQ(interpolate(img, 0, 0.5), 25);
  EXPECT_FLOAT_EQ(interpolate(img, 0.5, 0.5), 100);
  EXPECT_FLOAT_EQ(interpolate(img, 0.25, 0.75), 0.25f * (0.75f * 0 + 0.25f * 100) +
                                                    0.75f * (0.75f * 50 + 0.25f * 250));
  EXPECT_TRUE(canInterpolate(img, 0.99, 0.5));
  EXPECT_FALSE(canInterpolate(img, 1.0, 0.5));
}

TEST(Bicubic, PixelsAtTheirCentresAndQuadraticsExactly) {
  // Keys' cubic convolution (a = -0.5) interpolates the samples and reproduces polynomials up
  // to degree two: on I(x, y) = x^2 + 2 y + 3 it is exact between the pixel centres too.
  cv::Mat img(12, 12, CV_8UC1);
  for (int y = 0; y < img.rows; ++y)
    for (int x = 0; x < img.cols; ++x) img.at<uchar>(y, x) = uchar(x * x + 2 * y + 3);
  EXPECT_FLOAT_EQ(interpolateCubic(img, 5, 7), img.at<uchar>(7, 5));
  for (const auto& [x, y] : {std::pair{3.25, 4.5}, {6.7, 2.1}, {8.99, 9.01}})
    EXPECT_NEAR(interpolateCubic(img, x, y), x * x + 2 * y + 3, 1e-4) << x << ", " << y;
}

TEST(Bicubic, GridSamplesEqualPointSamples) {
  cv::Mat img(40, 50, CV_8UC1);
  cv::randu(img, 0, 256);
  for (const auto& [x0, y0] : {std::pair{1.0, 1.0}, {3.37, 10.81}, {20.5, 7.999}, {38.01, 26.6}}) {
    float grid[8 * 8];
    interpolateCubicGrid(img, x0, y0, 8, 8, grid);
    for (int j = 0; j < 8; ++j)
      for (int i = 0; i < 8; ++i)
        EXPECT_NEAR(grid[j * 8 + i], interpolateCubic(img, x0 + i, y0 + j), 1e-4)
            << "(" << x0 + i << ", " << y0 + j << ")";
  }
  float small[4 * 3];
  interpolateCubicGrid(img, 2.5, 3.5, 4, 3, small);  // non-square
  EXPECT_NEAR(small[2 * 4 + 3], interpolateCubic(img, 5.5, 5.5), 1e-4);
  EXPECT_THROW(interpolateCubicGrid(img, 2, 2, 17, 4, small), std::invalid_argument);
}

TEST(Bilinear, GridSamplesEqualPointSamples) {
  cv::Mat img(30, 40, CV_8UC1);
  cv::randu(img, 0, 256);
  for (const auto& [x0, y0] : {std::pair{0.0, 0.0}, {3.37, 10.81}, {20.5, 7.999}, {33.01, 23.6}}) {
    float grid[6 * 6];
    interpolateGrid(img, x0, y0, 6, 6, grid);
    for (int j = 0; j < 6; ++j)
      for (int i = 0; i < 6; ++i)
        EXPECT_NEAR(grid[j * 6 + i], interpolate(img, x0 + i, y0 + j), 1e-4)
            << "(" << x0 + i << ", " << y0 + j << ")";
  }
  float row[5 * 2];
  interpolateGrid(img, 2.25, 3.75, 5, 2, row);  // non-square: the index is j * w + i
  EXPECT_NEAR(row[1 * 5 + 4], interpolate(img, 6.25, 4.75), 1e-4);
}

TEST(ShiTomasi, CornerScoresAndEdgesDoNot) {
  cv::Mat corner(40, 40, CV_8UC1, cv::Scalar(0));
  corner(cv::Rect(20, 20, 20, 20)).setTo(200);  // a bright quadrant: a corner at (20, 20)
  cv::Mat edge(40, 40, CV_8UC1, cv::Scalar(0));
  edge.colRange(20, 40).setTo(200);
  const cv::Mat flat(40, 40, CV_8UC1, cv::Scalar(90));
  EXPECT_GT(shiTomasiScore(corner, 20, 20), 100.0);
  EXPECT_NEAR(shiTomasiScore(edge, 20, 20), 0.0, 1e-9);  // one gradient direction only
  EXPECT_NEAR(shiTomasiScore(flat, 20, 20), 0.0, 1e-9);
  EXPECT_EQ(shiTomasiScore(corner, 4, 20), 0.0);  // within 5 px of the border
  EXPECT_GT(shiTomasiScore(corner, 5, 5), -1e-9);
  // The definition recomputed: the smaller eigenvalue of [[xx, xy], [xy, yy]] over the box
  // [16, 24)^2, written here as (xx + yy - sqrt((xx - yy)^2 + 4 xy^2)) / 2.
  double xx = 0, yy = 0, xy = 0;
  for (int y = 16; y < 24; ++y)
    for (int x = 16; x < 24; ++x) {
      const double dx = double(corner.at<uchar>(y, x + 1)) - corner.at<uchar>(y, x - 1);
      const double dy = double(corner.at<uchar>(y + 1, x)) - corner.at<uchar>(y - 1, x);
      xx += dx * dx;
      yy += dy * dy;
      xy += dx * dy;
    }
  xx /= 128;
  yy /= 128;
  xy /= 128;
  const double expected = 0.5 * (xx + yy - std::sqrt((xx - yy) * (xx - yy) + 4 * xy * xy));
  EXPECT_NEAR(shiTomasiScore(corner, 20, 20), expected, 1e-9);
}

TEST(FeatureDetection, GridKeepsTheBestCornerOfEveryCell) {
  const cv::Mat img = fastTestImage();
  if (img.empty()) GTEST_SKIP() << "reference data not found at " << kData;
  ASSERT_EQ(img.size(), cv::Size(752, 480));
  const ImagePyramid p = buildPyramid(img, 4);
  DetectorOptions o;
  o.min_score = 0;         // every cell winner counts
  o.max_features = 10000;  // no cap
  const FeatureGrid grid(img.cols, img.rows, o.cell_size);
  const auto features = detectFeatures(p, o, grid);

  // Brute force: every corner of every level, the maximum per cell.
  std::map<int, double> best;
  size_t all = 0;
  for (int l = 0; l < 4; ++l)
    for (const Corner& c : levelCorners(p[l], l, o.fast_threshold)) {
      ++all;
      const int cell = int(c.px.y()) / o.cell_size * grid.cols() + int(c.px.x()) / o.cell_size;
      best[cell] = std::max(best.count(cell) ? best[cell] : -1.0, c.score);
    }
  ASSERT_GT(all, 500u) << "the FAST test image has many corners";
  std::map<int, int> per_cell;
  for (const auto& f : features) {
    const int cell = grid.cellOf(f.px);
    ++per_cell[cell];
    ASSERT_TRUE(best.count(cell));
    EXPECT_EQ(f.score, best[cell]) << "cell " << cell;
    // A level-L corner sits on a level-L pixel centre.
    const double x_level = levelFromBase(f.px.x(), f.level);
    EXPECT_EQ(x_level, std::round(x_level));
  }
  for (const auto& [cell, n] : per_cell) EXPECT_EQ(n, 1) << "cell " << cell;
  size_t cells_with_positive = 0;
  for (const auto& [cell, s] : best) cells_with_positive += s > 0;
  EXPECT_EQ(features.size(), cells_with_positive);
}

TEST(FeatureDetection, ThresholdCapAndOccupiedCells) {
  const cv::Mat img = fastTestImage();
  if (img.empty()) GTEST_SKIP() << "reference data not found at " << kData;
  const ImagePyramid p = buildPyramid(img, 4);
  DetectorOptions o;  // CNN-SVO: score > 30, at most 200
  FeatureGrid grid(img.cols, img.rows, o.cell_size);
  const auto features = detectFeatures(p, o, grid);
  ASSERT_FALSE(features.empty());
  EXPECT_LE(features.size(), 200u);
  for (const auto& f : features) EXPECT_GT(f.score, 30.0);
  // A cap keeps the strongest.
  DetectorOptions capped = o;
  capped.max_features = 10;
  const auto top = detectFeatures(p, capped, grid);
  ASSERT_EQ(top.size(), 10u);
  std::vector<double> scores;
  for (const auto& f : features) scores.push_back(f.score);
  std::sort(scores.rbegin(), scores.rend());
  for (const auto& f : top) EXPECT_GE(f.score, scores[9]);
  // Occupied cells get no new feature.
  for (const auto& f : top) grid.occupy(f.px);
  for (const auto& f : detectFeatures(p, o, grid)) EXPECT_FALSE(grid.occupied(grid.cellOf(f.px)));
}

TEST(FeatureDetection, AGridOfNoSizeIsAnErrorNotADivisionByZero) {
  EXPECT_THROW(FeatureGrid(100, 50, 0), std::invalid_argument);
  EXPECT_THROW(FeatureGrid(0, 50, 25), std::invalid_argument);
  const FeatureGrid grid(101, 50, 25);  // a partial cell at the right border
  EXPECT_EQ(grid.cols(), 5);
  EXPECT_EQ(grid.rows(), 2);
}
