#include "kernels/upsample.hpp"

#include <stdexcept>
#include <string>

namespace cnnsvo::kernels {

void upsampleNearest2x(const Tensor& in, Tensor& out, int out_c_offset) {
  if (out.height != 2 * in.height || out.width != 2 * in.width || out_c_offset < 0 ||
      out.channels < out_c_offset + in.channels)
    throw std::invalid_argument("upsampleNearest2x: output is " +
                                shapeString(out.channels, out.height, out.width) +
                                ", expected at least " +
                                shapeString(out_c_offset + in.channels, 2 * in.height,
                                            2 * in.width));
  for (int c = 0; c < in.channels; ++c)
    for (int y = 0; y < out.height; ++y)
      for (int x = 0; x < out.width; ++x)
        out.at(out_c_offset + c, y, x) = in.at(c, y / 2, x / 2);
}

Tensor upsampleNearest2x(const Tensor& in) {
  Tensor out(in.channels, 2 * in.height, 2 * in.width);
  upsampleNearest2x(in, out, 0);
  return out;
}

}  // namespace cnnsvo::kernels
