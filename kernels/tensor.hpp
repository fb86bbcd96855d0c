#pragma once
// Tensors of the depth network: float32, one image (batch 1), layout NCHW without the N, i.e.
// [channels][height][width], contiguous: element (c, y, x) is data[(c * height + y) * width + x].
// The same layout is used by the shaders (../shaders/) and by the gpu module's buffers, so a
// tensor uploads and downloads as one memcpy. A channel slice [c0, c0 + n) of a tensor is one
// contiguous range starting at c0 * height * width: channel concatenation is free when the
// producers write into channel offsets of one larger tensor (every op here takes an output
// channel offset).
#include <cstddef>
#include <stdexcept>
#include <string>
#include <vector>

namespace cnnsvo::kernels {

struct Tensor {
  int channels = 0, height = 0, width = 0;
  std::vector<float> data;  // channels * height * width floats, NCHW

  Tensor() = default;
  Tensor(int c, int h, int w, float fill = 0.0f) : channels(c), height(h), width(w) {
    if (c < 0 || h < 0 || w < 0) throw std::invalid_argument("kernels::Tensor: negative extent");
    data.assign(static_cast<std::size_t>(c) * h * w, fill);
  }

  std::size_t size() const { return data.size(); }
  std::size_t plane() const { return static_cast<std::size_t>(height) * width; }
  std::size_t index(int c, int y, int x) const {
    return (static_cast<std::size_t>(c) * height + y) * width + x;
  }
  float& at(int c, int y, int x) { return data[index(c, y, x)]; }
  float at(int c, int y, int x) const { return data[index(c, y, x)]; }
};

// "CxHxW" for error messages.
inline std::string shapeString(int c, int h, int w) {
  return std::to_string(c) + "x" + std::to_string(h) + "x" + std::to_string(w);
}

}  // namespace cnnsvo::kernels
