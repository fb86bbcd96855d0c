#include "kernels/conv2d.hpp"

#include <algorithm>
#include <cmath>
#include <stdexcept>
#include <string>

namespace cnnsvo::kernels {

const char* epilogueName(Epilogue e) {
  switch (e) {
    case Epilogue::None: return "none";
    case Epilogue::Elu: return "elu";
    case Epilogue::Sigmoid03: return "0.3*sigmoid";
    case Epilogue::ResidualElu: return "residual+elu";
  }
  return "?";
}

int convOutputSize(int in, int kernel, int stride) {
  if (kernel < 1 || stride < 1) throw std::invalid_argument("convOutputSize: kernel and stride must be >= 1");
  const int p = convPadding(kernel);
  const int span = in + 2 * p - kernel;
  if (in < 1 || span < 0)
    throw std::invalid_argument("convOutputSize: input extent " + std::to_string(in) +
                                " too small for kernel " + std::to_string(kernel));
  return span / stride + 1;
}

ConvWeights::ConvWeights(int k, int in_channels, int out_channels)
    : kernel(k), cin(in_channels), cout(out_channels) {
  if (k < 1 || in_channels < 1 || out_channels < 1)
    throw std::invalid_argument("ConvWeights: kernel and channel counts must be >= 1");
  hwio.assign(static_cast<std::size_t>(k) * k * in_channels * out_channels, 0.0f);
  bias.assign(static_cast<std::size_t>(out_channels), 0.0f);
}

void ConvWeights::validate() const {
  if (kernel < 1 || cin < 1 || cout < 1)
    throw std::invalid_argument("ConvWeights: kernel and channel counts must be >= 1");
  if (hwio.size() != static_cast<std::size_t>(kernel) * kernel * cin * cout)
    throw std::invalid_argument("ConvWeights: weights have " + std::to_string(hwio.size()) +
                                " values, expected kh*kw*cin*cout = " +
                                std::to_string(kernel * kernel * cin * cout));
  if (bias.size() != static_cast<std::size_t>(cout))
    throw std::invalid_argument("ConvWeights: bias has " + std::to_string(bias.size()) +
                                " values, expected cout = " + std::to_string(cout));
}

std::vector<float> packConvWeightsBlocked(const ConvWeights& w) {
  w.validate();
  const int B = kConvOutputBlock, k = w.kernel;
  const int blocks = convOutputBlocks(w.cout);
  std::vector<float> packed(static_cast<std::size_t>(blocks) * k * k * w.cin * B, 0.0f);
  for (int b = 0; b < blocks; ++b)
    for (int ky = 0; ky < k; ++ky)
      for (int kx = 0; kx < k; ++kx)
        for (int ci = 0; ci < w.cin; ++ci)
          for (int j = 0; j < B; ++j) {
            const int co = b * B + j;
            if (co >= w.cout) continue;
            packed[((((static_cast<std::size_t>(b) * k + ky) * k + kx) * w.cin + ci) * B) + j] =
                w.w(ky, kx, ci, co);
          }
  return packed;
}

std::vector<float> packConvBiasBlocked(const ConvWeights& w) {
  w.validate();
  std::vector<float> packed(static_cast<std::size_t>(convOutputBlocks(w.cout)) * kConvOutputBlock,
                            0.0f);
  for (int co = 0; co < w.cout; ++co) packed[static_cast<std::size_t>(co)] = w.bias[co];
  return packed;
}

namespace {
inline float elu(float v) { return v > 0.0f ? v : std::exp(v) - 1.0f; }
inline float sigmoid03(float v) { return 0.3f / (1.0f + std::exp(-v)); }
}  // namespace

float applyEpilogue(Epilogue e, float v, float residual) {
  switch (e) {
    case Epilogue::None: return v;
    case Epilogue::Elu: return elu(v);
    case Epilogue::Sigmoid03: return sigmoid03(v);
    case Epilogue::ResidualElu: return elu(v + residual);
  }
  return v;
}

void conv2d(const Tensor& in, const ConvWeights& w, int stride, Epilogue epilogue,
            const Tensor* residual, Tensor& out, int out_c_offset) {
  w.validate();
  if (in.channels != w.cin)
    throw std::invalid_argument("conv2d: input has " + std::to_string(in.channels) +
                                " channels, weights expect " + std::to_string(w.cin));
  const int k = w.kernel, p = convPadding(k);
  const int oh = convOutputSize(in.height, k, stride), ow = convOutputSize(in.width, k, stride);
  if (out.height != oh || out.width != ow || out_c_offset < 0 ||
      out.channels < out_c_offset + w.cout)
    throw std::invalid_argument("conv2d: output is " +
                                shapeString(out.channels, out.height, out.width) +
                                ", expected at least " +
                                shapeString(out_c_offset + w.cout, oh, ow));
  if ((epilogue == Epilogue::ResidualElu) != (residual != nullptr))
    throw std::invalid_argument("conv2d: a residual is given exactly with the residual+elu epilogue");
  if (residual && (residual->channels != w.cout || residual->height != oh || residual->width != ow))
    throw std::invalid_argument("conv2d: residual is " +
                                shapeString(residual->channels, residual->height, residual->width) +
                                ", expected " + shapeString(w.cout, oh, ow));

  std::vector<float> acc(static_cast<std::size_t>(oh) * ow);
  for (int co = 0; co < w.cout; ++co) {
    std::fill(acc.begin(), acc.end(), 0.0f);
    for (int ky = 0; ky < k; ++ky)
      for (int kx = 0; kx < k; ++kx)
        for (int ci = 0; ci < w.cin; ++ci) {
          const float wv = w.w(ky, kx, ci, co);
          for (int oy = 0; oy < oh; ++oy) {
            const int iy = oy * stride - p + ky;
            if (iy < 0 || iy >= in.height) continue;
            const float* row = &in.data[in.index(ci, iy, 0)];
            float* arow = &acc[static_cast<std::size_t>(oy) * ow];
            for (int ox = 0; ox < ow; ++ox) {
              const int ix = ox * stride - p + kx;
              if (ix >= 0 && ix < in.width) arow[ox] += wv * row[ix];
            }
          }
        }
    float* dst = &out.data[out.index(out_c_offset + co, 0, 0)];
    const float b = w.bias[co];
    for (std::size_t i = 0; i < acc.size(); ++i) {
      // bias added after the sum, as in the shader (which starts from 0 and adds bias last)
      const float r = residual ? residual->data[residual->index(co, 0, 0) + i] : 0.0f;
      dst[i] = applyEpilogue(epilogue, acc[i] + b, r);
    }
  }
}

Tensor conv2d(const Tensor& in, const ConvWeights& w, int stride, Epilogue epilogue,
              const Tensor* residual) {
  Tensor out(w.cout, convOutputSize(in.height, w.kernel, stride),
             convOutputSize(in.width, w.kernel, stride));
  conv2d(in, w, stride, epilogue, residual, out, 0);
  return out;
}

}  // namespace cnnsvo::kernels
