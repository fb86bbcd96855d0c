#pragma once
// Nearest-neighbour x2 upsampling (tf.image.resize_nearest_neighbor to [2h, 2w] with
// align_corners = False): pure 2x2 replication, out(c, y, x) = in(c, y / 2, x / 2).
#include "kernels/tensor.hpp"

namespace cnnsvo::kernels {

// out[out_c_offset + c] = up(in[c]); out must be 2h x 2w with at least out_c_offset + in.channels
// channels; other channels are left untouched.
void upsampleNearest2x(const Tensor& in, Tensor& out, int out_c_offset = 0);
Tensor upsampleNearest2x(const Tensor& in);

}  // namespace cnnsvo::kernels
