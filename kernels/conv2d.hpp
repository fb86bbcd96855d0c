#pragma once
// 2-D convolution as monodepth builds it (conv() in monodepth_model.py): explicit zero padding
// p = (k - 1) / 2 on every side, then a VALID convolution with stride s, plus bias and a fused
// epilogue. Output size: floor((in + 2p - k) / s) + 1 (NOT TensorFlow "SAME", which pads
// stride-2 convolutions asymmetrically).
//
// Weights (ConvWeights::hwio) are kept in the TensorFlow checkpoint layout HWIO
// [kh][kw][cin][cout], so a checkpoint tensor is used as is by this CPU twin. The shader
// (shaders/conv2d.comp) reads the blocked layout made by packConvWeightsBlocked().
#include <cstdint>
#include <vector>

#include "kernels/tensor.hpp"

namespace cnnsvo::kernels {

// Fused epilogue after bias. Values match the shader's EPILOGUE specialization constant.
enum class Epilogue : std::uint32_t {
  None = 0,         // y = conv + bias
  Elu = 1,          // y = elu(conv + bias), elu(v) = v > 0 ? v : exp(v) - 1
  Sigmoid03 = 2,    // y = 0.3 * sigmoid(conv + bias)   (monodepth get_disp)
  ResidualElu = 3,  // y = elu(conv + bias + residual)  (end of a resconv block)
};

const char* epilogueName(Epilogue e);

// The epilogue applied to v = conv + bias; `residual` is used by ResidualElu only.
float applyEpilogue(Epilogue e, float v, float residual = 0.0f);

inline int convPadding(int kernel) { return (kernel - 1) / 2; }
// floor((in + 2p - k) / s) + 1; throws std::invalid_argument when that is < 1.
int convOutputSize(int in, int kernel, int stride);

struct ConvWeights {
  int kernel = 0;  // kh == kw
  int cin = 0, cout = 0;
  std::vector<float> hwio;  // [kh][kw][cin][cout]: hwio[((ky * k + kx) * cin + ci) * cout + co]
  std::vector<float> bias;  // [cout]

  ConvWeights() = default;
  ConvWeights(int k, int in_channels, int out_channels);
  float w(int ky, int kx, int ci, int co) const {
    return hwio[((static_cast<std::size_t>(ky) * kernel + kx) * cin + ci) * cout + co];
  }
  void validate() const;  // sizes consistent; throws std::invalid_argument
};

// Output channels per shader invocation; the blocked layout pads cout up to a multiple of it.
inline constexpr int kConvOutputBlock = 8;
inline int convOutputBlocks(int cout) { return (cout + kConvOutputBlock - 1) / kConvOutputBlock; }

// Shader weight layout "blocked HWIO": the output channels are split into blocks of 8 and the
// block index is moved outermost, [cout/8][kh][kw][cin][8], zero-padded to whole blocks:
//   packed[(((b * k + ky) * k + kx) * cin + ci) * 8 + j] = w(ky, kx, ci, co = 8b + j).
// One invocation of conv2d.comp computes the 8 channels of one block for 4 pixels, reading the
// 8 weights of one (ky, kx, ci) as two vec4 with consecutive loads as ci advances.
std::vector<float> packConvWeightsBlocked(const ConvWeights& w);
// Bias zero-padded to convOutputBlocks(cout) * 8.
std::vector<float> packConvBiasBlocked(const ConvWeights& w);

// out[out_c_offset + co] = epilogue(conv(in) + bias (+ residual[co])) for co in [0, cout).
// out must already have the output height/width and at least out_c_offset + cout channels; the
// other channels of out are left untouched. residual (ResidualElu only, else nullptr) has the
// shape cout x out_h x out_w. Accumulation in float, order (ky, kx, ci) per output as in the
// shader.
void conv2d(const Tensor& in, const ConvWeights& w, int stride, Epilogue epilogue,
            const Tensor* residual, Tensor& out, int out_c_offset = 0);

// Convenience: allocates the output (cout x out_h x out_w).
Tensor conv2d(const Tensor& in, const ConvWeights& w, int stride, Epilogue epilogue,
              const Tensor* residual = nullptr);

}  // namespace cnnsvo::kernels
