#include "kernels/input_prep.hpp"

#include <algorithm>
#include <cmath>
#include <string>
#include <vector>

namespace cnnsvo::kernels {

namespace {

struct Tap {
  int index;
  float weight;
};

// The weights of one output index along one axis (see the header). Kept in float and in this
// exact form because shaders/input_prep.comp evaluates the same expressions.
std::vector<Tap> axisTaps(int out, int src, int dst, ResizeFilter filter) {
  const float scale = float(src) / float(dst);
  std::vector<Tap> taps;
  if (filter == ResizeFilter::Area && scale >= 1.0f) {
    const float begin = float(out) * scale, end = float(out + 1) * scale;
    const int first = int(std::floor(begin));
    const int last = std::min(src - 1, int(std::ceil(end)) - 1);
    for (int i = first; i <= last; ++i) {
      // Float rounding can leave a zero-length overlap at the end: a tap of weight 0, as in
      // the shader, so both read the same pixels.
      const float overlap = std::min(float(i + 1), end) - std::max(float(i), begin);
      taps.push_back({i, overlap > 0.0f ? overlap / scale : 0.0f});
    }
    return taps;
  }
  const float f = std::clamp((float(out) + 0.5f) * scale - 0.5f, 0.0f, float(src - 1));
  const int i0 = int(std::floor(f));
  const float a = f - float(i0);
  taps.push_back({i0, 1.0f - a});
  if (i0 + 1 < src) taps.push_back({i0 + 1, a});
  return taps;
}

// Source channel of network channel c (R, G, B).
int sourceChannel(PixelOrder order, int c) {
  switch (order) {
    case PixelOrder::Grey: return 0;
    case PixelOrder::Rgb: return c;
    case PixelOrder::Bgr: return 2 - c;
  }
  return 0;
}

}  // namespace

void validateImage(const ImageU8View& image) {
  if (image.order != PixelOrder::Grey && image.order != PixelOrder::Rgb &&
      image.order != PixelOrder::Bgr)
    throw std::invalid_argument("input image: pixel order " +
                                std::to_string(std::uint32_t(image.order)) +
                                " (expected grey, RGB or BGR)");
  if (!image.data || image.width <= 0 || image.height <= 0)
    throw std::invalid_argument("input image: empty (expected an 8-bit grey or colour image)");
  if (image.stride < std::size_t(image.width) * std::size_t(image.channels()))
    throw std::invalid_argument("input image: row stride " + std::to_string(image.stride) +
                                " bytes is shorter than a row of " +
                                std::to_string(image.width * image.channels()));
}

int resizeTaps(int src, int dst, ResizeFilter filter) {
  int most = 0;
  for (int o = 0; o < dst; ++o) most = std::max(most, int(axisTaps(o, src, dst, filter).size()));
  return most;
}

void prepareInput(const ImageU8View& image, ResizeFilter filter, Tensor& out, int out_c_offset) {
  validateImage(image);
  if (out_c_offset < 0 || out_c_offset + 3 > out.channels || out.width <= 0 || out.height <= 0)
    throw std::invalid_argument("prepareInput: output " +
                                shapeString(out.channels, out.height, out.width) +
                                " has no 3 channels at offset " + std::to_string(out_c_offset));
  std::vector<std::vector<Tap>> col_taps(std::size_t(out.width));
  for (int x = 0; x < out.width; ++x) col_taps[std::size_t(x)] = axisTaps(x, image.width, out.width, filter);
  const int nc = image.channels();
  for (int y = 0; y < out.height; ++y) {
    const std::vector<Tap> row_taps = axisTaps(y, image.height, out.height, filter);
    for (int x = 0; x < out.width; ++x)
      for (int c = 0; c < 3; ++c) {
        const int sc = sourceChannel(image.order, c);
        float sum = 0.0f;
        for (const Tap& ty : row_taps) {
          const std::uint8_t* row = image.data + std::size_t(ty.index) * image.stride;
          float row_sum = 0.0f;
          for (const Tap& tx : col_taps[std::size_t(x)])
            row_sum += tx.weight * float(row[std::size_t(tx.index) * nc + sc]);
          sum += ty.weight * row_sum;
        }
        out.at(out_c_offset + c, y, x) = sum / 255.0f;
      }
  }
}

Tensor prepareInput(const ImageU8View& image, int width, int height, ResizeFilter filter) {
  Tensor out(3, height, width, 0.0f);
  prepareInput(image, filter, out);
  return out;
}

}  // namespace cnnsvo::kernels
