#include "kernels/maxpool.hpp"

#include <algorithm>
#include <stdexcept>
#include <string>

namespace cnnsvo::kernels {

int maxpoolOutputSize(int in) {
  if (in < 1) throw std::invalid_argument("maxpoolOutputSize: input extent must be >= 1");
  return (in + 2 - 3) / 2 + 1;
}

void maxpool3x3s2(const Tensor& in, Tensor& out, int out_c_offset) {
  const int oh = maxpoolOutputSize(in.height), ow = maxpoolOutputSize(in.width);
  if (out.height != oh || out.width != ow || out_c_offset < 0 ||
      out.channels < out_c_offset + in.channels)
    throw std::invalid_argument("maxpool3x3s2: output is " +
                                shapeString(out.channels, out.height, out.width) +
                                ", expected at least " +
                                shapeString(out_c_offset + in.channels, oh, ow));
  for (int c = 0; c < in.channels; ++c)
    for (int oy = 0; oy < oh; ++oy)
      for (int ox = 0; ox < ow; ++ox) {
        bool padded = false;  // the window covers at least one zero of the padding
        float m = 0.0f;
        bool first = true;
        for (int dy = 0; dy < 3; ++dy)
          for (int dx = 0; dx < 3; ++dx) {
            const int iy = oy * 2 - 1 + dy, ix = ox * 2 - 1 + dx;
            if (iy < 0 || iy >= in.height || ix < 0 || ix >= in.width) {
              padded = true;
              continue;
            }
            const float v = in.at(c, iy, ix);
            m = first ? v : std::max(m, v);
            first = false;
          }
        if (padded) m = std::max(m, 0.0f);
        out.at(out_c_offset + c, oy, ox) = m;
      }
}

Tensor maxpool3x3s2(const Tensor& in) {
  Tensor out(in.channels, maxpoolOutputSize(in.height), maxpoolOutputSize(in.width));
  maxpool3x3s2(in, out, 0);
  return out;
}

}  // namespace cnnsvo::kernels
