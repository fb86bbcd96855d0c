// CPU twins of the network operations (kernels/) against small hand-computed answers.
#include <gtest/gtest.h>

#include <cmath>
#include <stdexcept>

#include "kernels/conv2d.hpp"
#include "kernels/maxpool.hpp"
#include "kernels/upsample.hpp"
#include "kernels/winograd.hpp"

namespace k = cnnsvo::kernels;

namespace {

// 1 x 4 x 4 with values 1..16 row-major.
k::Tensor ramp4x4(float sign = 1.0f) {
  k::Tensor t(1, 4, 4);
  for (int i = 0; i < 16; ++i) t.data[static_cast<std::size_t>(i)] = sign * static_cast<float>(i + 1);
  return t;
}

k::ConvWeights ones3x3() {
  k::ConvWeights w(3, 1, 1);
  for (auto& v : w.hwio) v = 1.0f;
  return w;
}

}  // namespace

TEST(KernelsTensor, NchwIndexing) {
  k::Tensor t(2, 3, 4);
  EXPECT_EQ(t.size(), 24u);
  EXPECT_EQ(t.index(1, 2, 3), 23u);
  EXPECT_EQ(t.index(1, 0, 0), 12u);  // a channel is one contiguous plane
  EXPECT_THROW(k::Tensor(-1, 1, 1), std::invalid_argument);
}

TEST(KernelsConv2d, OutputSizeIsExplicitPadThenValid) {
  // floor((in + 2p - k) / s) + 1 with p = (k - 1) / 2
  EXPECT_EQ(k::convOutputSize(256, 7, 2), 128);
  EXPECT_EQ(k::convOutputSize(5, 7, 2), 3);
  EXPECT_EQ(k::convOutputSize(7, 1, 2), 4);
  EXPECT_EQ(k::convOutputSize(4, 3, 2), 2);
  EXPECT_EQ(k::convOutputSize(5, 3, 2), 3);
  EXPECT_EQ(k::convOutputSize(9, 3, 1), 9);
  EXPECT_EQ(k::convOutputSize(1, 7, 1), 1);
  EXPECT_THROW(k::convOutputSize(0, 3, 1), std::invalid_argument);
}

TEST(KernelsConv2d, Box3x3WithZeroPaddingKnownAnswer) {
  const auto out = k::conv2d(ramp4x4(), ones3x3(), 1, k::Epilogue::None);
  const float expected[16] = {14, 24, 30, 22, 33, 54, 63, 45, 57, 90, 99, 69, 46, 72, 78, 54};
  ASSERT_EQ(out.channels, 1);
  ASSERT_EQ(out.height, 4);
  ASSERT_EQ(out.width, 4);
  for (int i = 0; i < 16; ++i) EXPECT_FLOAT_EQ(out.data[static_cast<std::size_t>(i)], expected[i]) << i;
}

TEST(KernelsConv2d, Stride2PadsSymmetricallyNotTfSame) {
  // Symmetric pad 1 then VALID stride 2 samples the stride-1 result at (0,0),(0,2),(2,0),(2,2);
  // TF "SAME" would sample (1,1),(1,3),(3,1),(3,3) = 54, 45, 69, 54.
  const auto out = k::conv2d(ramp4x4(), ones3x3(), 2, k::Epilogue::None);
  ASSERT_EQ(out.height, 2);
  ASSERT_EQ(out.width, 2);
  EXPECT_FLOAT_EQ(out.at(0, 0, 0), 14);
  EXPECT_FLOAT_EQ(out.at(0, 0, 1), 30);
  EXPECT_FLOAT_EQ(out.at(0, 1, 0), 57);
  EXPECT_FLOAT_EQ(out.at(0, 1, 1), 99);
}

TEST(KernelsConv2d, CorrelationOrientationOfHwioWeights) {
  // Only the top-centre tap (ky = 0, kx = 1) set: out(y, x) = in(y - 1, x), zero on row 0.
  k::ConvWeights w(3, 1, 1);
  w.hwio[(0 * 3 + 1) * 1 * 1] = 1.0f;
  const auto in = ramp4x4();
  const auto out = k::conv2d(in, w, 1, k::Epilogue::None);
  for (int y = 0; y < 4; ++y)
    for (int x = 0; x < 4; ++x)
      EXPECT_FLOAT_EQ(out.at(0, y, x), y == 0 ? 0.0f : in.at(0, y - 1, x)) << y << "," << x;
}

TEST(KernelsConv2d, ChannelMixingAndBiasOf1x1) {
  // cin 2, cout 3: out[co] = sum_ci w[ci][co] * in[ci] + b[co], HWIO [1][1][ci][co].
  k::ConvWeights w(1, 2, 3);
  const float wv[6] = {1, 2, 3,    // ci 0 -> co 0, 1, 2
                       10, 20, 30};  // ci 1
  for (int i = 0; i < 6; ++i) w.hwio[static_cast<std::size_t>(i)] = wv[i];
  w.bias = {0.5f, -1.0f, 2.0f};
  k::Tensor in(2, 1, 2);
  in.at(0, 0, 0) = 1;
  in.at(0, 0, 1) = 2;
  in.at(1, 0, 0) = 3;
  in.at(1, 0, 1) = 4;
  const auto out = k::conv2d(in, w, 1, k::Epilogue::None);
  for (int co = 0; co < 3; ++co)
    for (int x = 0; x < 2; ++x)
      EXPECT_FLOAT_EQ(out.at(co, 0, x),
                      wv[co] * in.at(0, 0, x) + wv[3 + co] * in.at(1, 0, x) + w.bias[co]);
}

TEST(KernelsConv2d, Epilogues) {
  k::ConvWeights w(1, 1, 1);
  w.hwio[0] = 1.0f;
  k::Tensor in(1, 1, 3);
  in.data = {-1.0f, 0.0f, 2.0f};
  auto none = k::conv2d(in, w, 1, k::Epilogue::None);
  EXPECT_FLOAT_EQ(none.data[0], -1.0f);
  auto elu = k::conv2d(in, w, 1, k::Epilogue::Elu);
  EXPECT_NEAR(elu.data[0], std::exp(-1.0) - 1.0, 1e-7);
  EXPECT_FLOAT_EQ(elu.data[1], 0.0f);
  EXPECT_FLOAT_EQ(elu.data[2], 2.0f);
  auto sig = k::conv2d(in, w, 1, k::Epilogue::Sigmoid03);
  EXPECT_NEAR(sig.data[0], 0.3 / (1.0 + std::exp(1.0)), 1e-7);
  EXPECT_FLOAT_EQ(sig.data[1], 0.15f);
  EXPECT_NEAR(sig.data[2], 0.3 / (1.0 + std::exp(-2.0)), 1e-7);
  k::Tensor res(1, 1, 3);
  res.data = {3.0f, -0.5f, -4.0f};  // sums 2, -0.5, -2
  auto re = k::conv2d(in, w, 1, k::Epilogue::ResidualElu, &res);
  EXPECT_FLOAT_EQ(re.data[0], 2.0f);
  EXPECT_NEAR(re.data[1], std::exp(-0.5) - 1.0, 1e-7);
  EXPECT_NEAR(re.data[2], std::exp(-2.0) - 1.0, 1e-7);
  EXPECT_THROW(k::conv2d(in, w, 1, k::Epilogue::ResidualElu), std::invalid_argument);
  EXPECT_THROW(k::conv2d(in, w, 1, k::Epilogue::Elu, &res), std::invalid_argument);
}

TEST(KernelsConv2d, WritesOnlyItsChannelRange) {
  k::Tensor out(5, 4, 4, 7.0f);  // channels 0, 1 and 3, 4 are someone else's
  k::conv2d(ramp4x4(), ones3x3(), 1, k::Epilogue::None, nullptr, out, 2);
  EXPECT_FLOAT_EQ(out.at(2, 1, 1), 54);
  for (int c : {0, 1, 3, 4})
    for (int i = 0; i < 16; ++i) EXPECT_EQ(out.data[out.index(c, 0, 0) + i], 7.0f);
  k::Tensor small(2, 4, 4);
  EXPECT_THROW(k::conv2d(ramp4x4(), ones3x3(), 1, k::Epilogue::None, nullptr, small, 2),
               std::invalid_argument);
}

TEST(KernelsConv2d, RejectsMismatchedWeights) {
  k::ConvWeights w(3, 2, 1);
  EXPECT_THROW(k::conv2d(ramp4x4(), w, 1, k::Epilogue::None), std::invalid_argument);  // cin
  w.hwio.pop_back();
  EXPECT_THROW(w.validate(), std::invalid_argument);
}

TEST(KernelsConv2d, BlockedPackingFromHwio) {
  k::ConvWeights w(3, 2, 10);  // 2 output blocks, the second 2/8 full
  for (std::size_t i = 0; i < w.hwio.size(); ++i) w.hwio[i] = static_cast<float>(i + 1);
  for (int co = 0; co < 10; ++co) w.bias[static_cast<std::size_t>(co)] = 100.0f + co;
  const auto p = k::packConvWeightsBlocked(w);
  ASSERT_EQ(p.size(), 2u * 3 * 3 * 2 * 8);
  for (int b = 0; b < 2; ++b)
    for (int ky = 0; ky < 3; ++ky)
      for (int kx = 0; kx < 3; ++kx)
        for (int ci = 0; ci < 2; ++ci)
          for (int j = 0; j < 8; ++j) {
            const int co = b * 8 + j;
            const float v = p[static_cast<std::size_t>((((b * 3 + ky) * 3 + kx) * 2 + ci) * 8 + j)];
            EXPECT_EQ(v, co < 10 ? w.w(ky, kx, ci, co) : 0.0f);
          }
  EXPECT_EQ(w.w(2, 1, 1, 9), w.hwio[((2 * 3 + 1) * 2 + 1) * 10 + 9]);
  const auto pb = k::packConvBiasBlocked(w);
  ASSERT_EQ(pb.size(), 16u);
  EXPECT_EQ(pb[9], 109.0f);
  EXPECT_EQ(pb[10], 0.0f);
}

TEST(KernelsMaxpool, OutputSize) {
  EXPECT_EQ(k::maxpoolOutputSize(128), 64);
  EXPECT_EQ(k::maxpoolOutputSize(4), 2);
  EXPECT_EQ(k::maxpoolOutputSize(5), 3);
  EXPECT_EQ(k::maxpoolOutputSize(1), 1);
}

TEST(KernelsMaxpool, KnownAnswer) {
  const auto out = k::maxpool3x3s2(ramp4x4());
  ASSERT_EQ(out.height, 2);
  EXPECT_FLOAT_EQ(out.at(0, 0, 0), 6);
  EXPECT_FLOAT_EQ(out.at(0, 0, 1), 8);
  EXPECT_FLOAT_EQ(out.at(0, 1, 0), 14);
  EXPECT_FLOAT_EQ(out.at(0, 1, 1), 16);
}

TEST(KernelsMaxpool, ZeroPaddingWinsAtTheBorderForNegativeInput) {
  // Windows touching the border see the zero padding; only (1,1) (rows/cols 1..3) is interior.
  const auto out = k::maxpool3x3s2(ramp4x4(-1.0f));
  EXPECT_EQ(out.at(0, 0, 0), 0.0f);
  EXPECT_EQ(out.at(0, 0, 1), 0.0f);
  EXPECT_EQ(out.at(0, 1, 0), 0.0f);
  EXPECT_FLOAT_EQ(out.at(0, 1, 1), -6.0f);  // max(-6, -7, -8, -10, ..., -16), no padding
}

TEST(KernelsMaxpool, WritesOnlyItsChannelRange) {
  k::Tensor out(3, 2, 2, 7.0f);
  k::maxpool3x3s2(ramp4x4(), out, 1);
  EXPECT_FLOAT_EQ(out.at(1, 1, 1), 16);
  for (int i = 0; i < 4; ++i) {
    EXPECT_EQ(out.data[static_cast<std::size_t>(i)], 7.0f);
    EXPECT_EQ(out.data[8 + static_cast<std::size_t>(i)], 7.0f);
  }
}

TEST(KernelsUpsample, DuplicatesEachValueIntoA2x2Block) {
  k::Tensor in(2, 2, 2);
  for (int i = 0; i < 8; ++i) in.data[static_cast<std::size_t>(i)] = static_cast<float>(i + 1);
  k::Tensor out(4, 4, 4, 7.0f);
  k::upsampleNearest2x(in, out, 1);
  const float c0[16] = {1, 1, 2, 2, 1, 1, 2, 2, 3, 3, 4, 4, 3, 3, 4, 4};
  for (int i = 0; i < 16; ++i) {
    EXPECT_EQ(out.data[out.index(1, 0, 0) + i], c0[i]) << i;
    EXPECT_EQ(out.data[out.index(2, 0, 0) + i], c0[i] + 4.0f) << i;
    EXPECT_EQ(out.data[out.index(0, 0, 0) + i], 7.0f);
    EXPECT_EQ(out.data[out.index(3, 0, 0) + i], 7.0f);
  }
  EXPECT_THROW(k::upsampleNearest2x(in, out, 3), std::invalid_argument);
}

// ---------------------------------------------------------------- Winograd F(2x2, 3x3)

TEST(KernelsWinograd, FilterTransformOfAllOnesKnownAnswer) {
  // G 1 = (1, 1.5, 0.5, 1), so U = G g G^T of the all-ones 3x3 filter is that vector's outer
  // product with itself.
  const std::vector<float> U = k::winogradFilterTransform(ones3x3());
  const float g1[4] = {1.0f, 1.5f, 0.5f, 1.0f};
  ASSERT_EQ(U.size(), 16u);
  for (int i = 0; i < 4; ++i)
    for (int j = 0; j < 4; ++j) EXPECT_FLOAT_EQ(U[static_cast<std::size_t>(4 * i + j)], g1[i] * g1[j]) << i << j;
  EXPECT_THROW(k::winogradFilterTransform(k::ConvWeights(1, 1, 1)), std::invalid_argument);
}

TEST(KernelsWinograd, InputTransformOfTheRampKnownAnswer) {
  // Tile (0, 0) of the 4x4 ramp covers rows / columns -1..2: the patch d has a zero first row
  // and column and d(r, c) = 4 (r - 1) + c for r, c >= 1. B^T d B by hand:
  //   B^T d = rows (d0 - d2, d1 + d2, d2 - d1, d1 - d3) = (-(0 5 6 7), (0 6 8 10), (0 4 4 4), (0 -8 -8 -8))
  // then the same on the columns of each row.
  const k::Tensor V = k::winogradInputTransform(ramp4x4());
  ASSERT_EQ(V.channels, 16);
  ASSERT_EQ(V.width, 4);  // 2 x 2 tiles
  const float expected[16] = {6, -11, -1, 2, -8, 14, 2, -4, -4, 8, 0, 0, 8, -16, 0, 0};
  for (int e = 0; e < 16; ++e) EXPECT_FLOAT_EQ(V.at(e, 0, 0), expected[e]) << "element " << e;
}

TEST(KernelsWinograd, ThreeStepsEqualTheDirectConvolution) {
  // Odd and even sizes (the last tiles cut off), a 1x1 image, every epilogue, an output slice.
  struct Case { int cin, cout, h, w; k::Epilogue e; int offset; };
  for (const Case c : {Case{1, 1, 4, 4, k::Epilogue::None, 0}, Case{3, 5, 7, 9, k::Epilogue::Elu, 0},
                       Case{8, 3, 1, 1, k::Epilogue::Sigmoid03, 2}, Case{6, 4, 5, 2, k::Epilogue::ResidualElu, 1},
                       Case{16, 9, 12, 10, k::Epilogue::Elu, 3}}) {
    SCOPED_TRACE(k::shapeString(c.cin, c.h, c.w) + " -> " + std::to_string(c.cout));
    k::Tensor in(c.cin, c.h, c.w);
    k::ConvWeights w(3, c.cin, c.cout);
    for (std::size_t i = 0; i < in.size(); ++i) in.data[i] = std::sin(0.37f * static_cast<float>(i) + 0.1f);
    for (std::size_t i = 0; i < w.hwio.size(); ++i) w.hwio[i] = 0.4f * std::cos(1.3f * static_cast<float>(i));
    for (int i = 0; i < c.cout; ++i) w.bias[static_cast<std::size_t>(i)] = 0.05f * static_cast<float>(i) - 0.1f;
    k::Tensor res(c.cout, c.h, c.w);
    for (std::size_t i = 0; i < res.size(); ++i) res.data[i] = std::cos(0.21f * static_cast<float>(i));
    const k::Tensor* r = c.e == k::Epilogue::ResidualElu ? &res : nullptr;
    k::Tensor direct(c.offset + c.cout + 1, c.h, c.w, 7.0f), winograd = direct;
    k::conv2d(in, w, 1, c.e, r, direct, c.offset);
    k::conv3x3Winograd(in, w, c.e, r, winograd, c.offset);
    double num = 0, den = 0;
    for (std::size_t i = 0; i < direct.size(); ++i) {
      num += std::pow(double(winograd.data[i]) - direct.data[i], 2);
      den += double(direct.data[i]) * direct.data[i];
    }
    EXPECT_LE(std::sqrt(num / den), 1e-6) << "relative L2 against the direct convolution";
    // channels outside the slice keep their value
    EXPECT_EQ(winograd.at(c.offset + c.cout, 0, 0), 7.0f);
    if (c.offset > 0) {
      EXPECT_EQ(winograd.at(0, 0, 0), 7.0f);
    }
  }
}
