#pragma once
// Input preparation of the depth network: an 8-bit camera image (grey, RGB or BGR, interleaved,
// any row stride) -> planar RGB float in [0, 1] at the network size. The network was trained on
// RGB, so BGR (OpenCV's order) is swapped and grey is replicated into the three channels.
//
// The resize is separable: out(y, x) = sum_j wy(y, j) * sum_i wx(x, i) * src(j, i) / 255, with
// per-axis weights (rows outer, columns inner, in increasing source index: the shader
// shaders/input_prep.comp sums in the same order).
//   Bilinear: half-pixel centres (OpenCV INTER_LINEAR, TF half_pixel_centers): the sample
//     position is f = (x + 0.5) * scale - 0.5 with scale = src / dst, clamped to [0, src - 1];
//     two taps floor(f) and floor(f) + 1 with weights 1 - a and a, a = f - floor(f).
//   Area: output pixel x averages the source interval [x * scale, (x + 1) * scale), each source
//     pixel weighted by the length it overlaps divided by scale (OpenCV INTER_AREA when
//     shrinking). An axis that is magnified (scale < 1) has no area to average and uses the
//     bilinear weights.
// The scale is computed in float on the host and handed to the shader, so both take the same taps.
#include <cstddef>
#include <cstdint>

#include "kernels/tensor.hpp"

namespace cnnsvo::kernels {

enum class PixelOrder : std::uint32_t { Grey = 0, Rgb = 1, Bgr = 2 };
enum class ResizeFilter : std::uint32_t { Bilinear = 0, Area = 1 };

// A view of an 8-bit image: channels 1 (Grey) or 3 (Rgb/Bgr), `stride` bytes per row.
struct ImageU8View {
  const std::uint8_t* data = nullptr;
  int width = 0, height = 0;
  std::size_t stride = 0;
  PixelOrder order = PixelOrder::Grey;

  int channels() const { return order == PixelOrder::Grey ? 1 : 3; }
};

// Throws std::invalid_argument for an empty view, a stride shorter than a row or an order that
// is not one of the enumerators.
void validateImage(const ImageU8View& image);

// Writes channels [out_c_offset, out_c_offset + 3) of `out` (its height x width is the network
// size); other channels are left untouched.
void prepareInput(const ImageU8View& image, ResizeFilter filter, Tensor& out, int out_c_offset = 0);
Tensor prepareInput(const ImageU8View& image, int width, int height, ResizeFilter filter);

// The largest number of source pixels one output pixel reads along an axis of `src` pixels
// resized to `dst` (2 for bilinear; the box width plus one for area). The shader's loops and
// the tests use it.
int resizeTaps(int src, int dst, ResizeFilter filter);

}  // namespace cnnsvo::kernels
