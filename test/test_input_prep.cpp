// Input preparation twin (kernels/input_prep.hpp): hand-computed answers, and OpenCV's float
// resize (INTER_LINEAR, INTER_AREA) as an independent oracle for the resize weights.
#include <gtest/gtest.h>

#include <string>

#include <cstdint>
#include <opencv2/imgproc.hpp>
#include <random>
#include <vector>

#include "kernels/input_prep.hpp"

namespace k = cnnsvo::kernels;

namespace {

cv::Mat randomImage(int w, int h, int type, unsigned seed) {
  cv::Mat m(h, w, type);
  std::mt19937 rng(seed);
  std::uniform_int_distribution<int> d(0, 255);
  for (int y = 0; y < h; ++y) {
    auto* row = m.ptr<std::uint8_t>(y);
    for (int i = 0; i < w * m.channels(); ++i) row[i] = static_cast<std::uint8_t>(d(rng));
  }
  return m;
}

k::ImageU8View view(const cv::Mat& m, k::PixelOrder order) {
  return k::ImageU8View{m.data, m.cols, m.rows, m.step[0], order};
}

// OpenCV's float resize of the BGR image, as planar RGB in [0, 1].
k::Tensor opencvOracle(const cv::Mat& bgr, int w, int h, int interpolation) {
  cv::Mat f, r;
  bgr.convertTo(f, CV_32FC3, 1.0 / 255.0);
  cv::resize(f, r, cv::Size(w, h), 0, 0, interpolation);
  k::Tensor t(3, h, w);
  for (int y = 0; y < h; ++y)
    for (int x = 0; x < w; ++x)
      for (int c = 0; c < 3; ++c) t.at(c, y, x) = r.at<cv::Vec3f>(y, x)[2 - c];
  return t;
}

float maxAbsDiff(const k::Tensor& a, const k::Tensor& b) {
  float m = 0;
  for (std::size_t i = 0; i < a.size(); ++i) m = std::max(m, std::abs(a.data[i] - b.data[i]));
  return m;
}

}  // namespace

TEST(InputPreparation, SameSizeIsTheBytesOver255InRgbOrder) {
  const cv::Mat bgr = randomImage(7, 5, CV_8UC3, 1);
  for (auto filter : {k::ResizeFilter::Bilinear, k::ResizeFilter::Area}) {
    const k::Tensor t = k::prepareInput(view(bgr, k::PixelOrder::Bgr), 7, 5, filter);
    for (int y = 0; y < 5; ++y)
      for (int x = 0; x < 7; ++x)
        for (int c = 0; c < 3; ++c)
          ASSERT_FLOAT_EQ(t.at(c, y, x), bgr.at<cv::Vec3b>(y, x)[2 - c] / 255.0f);
    // The same bytes read as RGB keep their order.
    const k::Tensor rgb = k::prepareInput(view(bgr, k::PixelOrder::Rgb), 7, 5, filter);
    EXPECT_FLOAT_EQ(rgb.at(0, 2, 3), bgr.at<cv::Vec3b>(2, 3)[0] / 255.0f);
  }
}

TEST(InputPreparation, HalvingAveragesEach2x2BlockWithBothFilters) {
  const cv::Mat grey = randomImage(8, 6, CV_8UC1, 2);
  for (auto filter : {k::ResizeFilter::Bilinear, k::ResizeFilter::Area}) {
    const k::Tensor t = k::prepareInput(view(grey, k::PixelOrder::Grey), 4, 3, filter);
    for (int y = 0; y < 3; ++y)
      for (int x = 0; x < 4; ++x) {
        const float mean = (grey.at<std::uint8_t>(2 * y, 2 * x) + grey.at<std::uint8_t>(2 * y, 2 * x + 1) +
                            grey.at<std::uint8_t>(2 * y + 1, 2 * x) +
                            grey.at<std::uint8_t>(2 * y + 1, 2 * x + 1)) /
                           (4 * 255.0f);
        for (int c = 0; c < 3; ++c) ASSERT_NEAR(t.at(c, y, x), mean, 1e-6) << "grey fills R, G, B";
      }
  }
}

TEST(InputPreparation, AreaShrinkByThreeIsTheBoxMeanWhereBilinearIsNot) {
  // A single bright pixel at (1, 1) in a 3x3 block: the area mean is 255 / 9 for the block;
  // bilinear at scale 3 samples exactly the centre pixel (f = 1), so it sees 255.
  cv::Mat grey(3, 3, CV_8UC1, cv::Scalar(0));
  grey.at<std::uint8_t>(1, 1) = 255;
  EXPECT_NEAR(k::prepareInput(view(grey, k::PixelOrder::Grey), 1, 1, k::ResizeFilter::Area).at(0, 0, 0),
              1.0f / 9, 1e-6);
  EXPECT_NEAR(k::prepareInput(view(grey, k::PixelOrder::Grey), 1, 1, k::ResizeFilter::Bilinear).at(0, 0, 0),
              1.0f, 1e-6);
}

TEST(InputPreparation, MatchesOpenCvFloatResize) {
  struct Case { int sw, sh, dw, dh, interpolation; };
  const Case cases[] = {
      {1241, 376, 512, 256, cv::INTER_LINEAR}, {1241, 376, 512, 256, cv::INTER_AREA},
      {300, 100, 128, 64, cv::INTER_LINEAR},   {300, 100, 128, 64, cv::INTER_AREA},
      {1248, 376, 512, 256, cv::INTER_AREA},   {50, 30, 128, 64, cv::INTER_LINEAR},
      {131, 67, 64, 64, cv::INTER_AREA}};
  for (const Case& c : cases) {
    SCOPED_TRACE(std::to_string(c.sw) + "x" + std::to_string(c.sh) + " -> " + std::to_string(c.dw) +
                 "x" + std::to_string(c.dh) + (c.interpolation == cv::INTER_AREA ? " area" : " linear"));
    const cv::Mat bgr = randomImage(c.sw, c.sh, CV_8UC3, unsigned(c.sw + c.dh));
    const k::Tensor ours = k::prepareInput(
        view(bgr, k::PixelOrder::Bgr), c.dw, c.dh,
        c.interpolation == cv::INTER_AREA ? k::ResizeFilter::Area : k::ResizeFilter::Bilinear);
    EXPECT_LT(maxAbsDiff(ours, opencvOracle(bgr, c.dw, c.dh, c.interpolation)), 2e-5f);
  }
}

TEST(InputPreparation, RowStrideIsHonouredAndOtherChannelsUntouched) {
  const cv::Mat big = randomImage(20, 10, CV_8UC3, 3);
  const cv::Mat roi = big(cv::Rect(3, 2, 11, 7));  // not continuous: stride 60 bytes
  ASSERT_FALSE(roi.isContinuous());
  const k::Tensor from_roi = k::prepareInput(view(roi, k::PixelOrder::Bgr), 5, 4, k::ResizeFilter::Area);
  const k::Tensor from_copy =
      k::prepareInput(view(roi.clone(), k::PixelOrder::Bgr), 5, 4, k::ResizeFilter::Area);
  EXPECT_EQ(from_roi.data, from_copy.data);
  k::Tensor five(5, 4, 5, -7.0f);
  k::prepareInput(view(roi, k::PixelOrder::Bgr), k::ResizeFilter::Area, five, 1);
  for (int y = 0; y < 4; ++y)
    for (int x = 0; x < 5; ++x) {
      EXPECT_EQ(five.at(0, y, x), -7.0f);
      EXPECT_EQ(five.at(4, y, x), -7.0f);
      EXPECT_EQ(five.at(2, y, x), from_copy.at(1, y, x));
    }
}

TEST(InputPreparation, BadViewsAreRejected) {
  const std::uint8_t px[12] = {};
  k::Tensor out(3, 2, 2);
  EXPECT_THROW(k::prepareInput(k::ImageU8View{nullptr, 2, 2, 6, k::PixelOrder::Rgb},
                               k::ResizeFilter::Bilinear, out),
               std::invalid_argument);
  EXPECT_THROW(k::prepareInput(k::ImageU8View{px, 2, 2, 5, k::PixelOrder::Rgb},
                               k::ResizeFilter::Bilinear, out),
               std::invalid_argument);
  try {  // a row of 2 x 3 bytes would fit: only the order is wrong
    k::prepareInput(k::ImageU8View{px, 2, 2, 6, k::PixelOrder(7)}, k::ResizeFilter::Bilinear, out);
    ADD_FAILURE() << "pixel order 7 accepted";
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("pixel order"), std::string::npos) << e.what();
  }
  k::Tensor two(2, 2, 2);
  EXPECT_THROW(k::prepareInput(k::ImageU8View{px, 2, 2, 2, k::PixelOrder::Grey},
                               k::ResizeFilter::Bilinear, two),
               std::invalid_argument);
}

TEST(InputPreparation, TapCountsBoundTheShaderLoops) {
  EXPECT_EQ(k::resizeTaps(1241, 512, k::ResizeFilter::Bilinear), 2);
  EXPECT_EQ(k::resizeTaps(1241, 512, k::ResizeFilter::Area), 4);  // box 2.42 wide, unaligned
  EXPECT_EQ(k::resizeTaps(8, 4, k::ResizeFilter::Area), 2);
  EXPECT_EQ(k::resizeTaps(50, 128, k::ResizeFilter::Area), 2) << "magnified: bilinear taps";
}
