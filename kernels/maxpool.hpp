#pragma once
// 3x3 max-pool with stride 2 as monodepth builds it (maxpool() in monodepth_model.py):
// tf.pad with ZEROS, p = 1 on every side, then max_pool2d(3, stride 2, VALID). The padding value
// is 0, not minus infinity: the input is post-ELU and may be negative, so a window touching the
// border yields max(0, ...). Output size floor((in + 2 - 3) / 2) + 1.
#include "kernels/tensor.hpp"

namespace cnnsvo::kernels {

int maxpoolOutputSize(int in);  // floor((in - 1) / 2) + 1; throws for in < 1

// out[out_c_offset + c] = pool(in[c]); out must have the pooled height/width and at least
// out_c_offset + in.channels channels; other channels are left untouched.
void maxpool3x3s2(const Tensor& in, Tensor& out, int out_c_offset = 0);
Tensor maxpool3x3s2(const Tensor& in);

}  // namespace cnnsvo::kernels
