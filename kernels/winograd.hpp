#pragma once
// 3x3 stride-1 convolution by Winograd's minimal filtering F(2x2, 3x3) (Lavin & Gray, "Fast
// Algorithms for Convolutional Neural Networks", 2016): the same result as conv2d() with
// kernel 3, stride 1 (zero padding 1), in 16 multiply-accumulates per 2x2 output tile and input
// channel instead of 36, i.e. 2.25x fewer. Three steps, each a shader (shaders/winograd_*.comp
// and the batched 1x1 pass of conv2d.comp) with its twin here:
//
//   1. input transform:  V[e][ci][t] = (B^T d B)[e], d = the 4x4 input patch of tile t
//                        (rows 2ty-1 .. 2ty+2, columns 2tx-1 .. 2tx+2, zeros outside);
//   2. batched product:  M[e][co][t] = sum_ci U[e][ci][co] V[e][ci][t], for e = 0..15: sixteen
//                        independent 1x1 convolutions over a 1 x T "image" of tiles;
//   3. output transform: y(2x2 tile t) = A^T M[.][co][t] A + bias, then the epilogue.
//
// U = G g G^T is the transformed 3x3 filter (computed once, at weight upload). Matrices:
//   B^T = [1 0 -1 0; 0 1 1 0; 0 -1 1 0; 0 1 0 -1],  G = [1 0 0; .5 .5 .5; .5 -.5 .5; 0 0 1],
//   A^T = [1 1 1 0; 0 1 -1 -1].
// e = 4 * i + j indexes the 4x4 transformed tile (row i, column j). Tiles t = ty * tiles_x + tx
// cover the output in 2x2 blocks, the last row / column of tiles cut off at an odd size.
//
// V and M are Tensors of 16 * cin (16 * cout) channels of height 1 and width T4 = T rounded up
// to a multiple of 4 (the columns past T are zero): batch e is the channel slice
// [e * cin, (e + 1) * cin), so the product is conv2d's 1x1 case on each slice, and its shader
// reads 4 tiles of a channel as one aligned vec4.
#include <vector>

#include "kernels/conv2d.hpp"
#include "kernels/tensor.hpp"

namespace cnnsvo::kernels {

inline constexpr int kWinogradTile = 2;       // output pixels per tile side
inline constexpr int kWinogradElements = 16;  // 4x4 transformed values per tile

// Whether a convolution can take this path (3x3, stride 1).
inline bool winogradApplies(int kernel, int stride) { return kernel == 3 && stride == 1; }

struct WinogradTiles {
  int tiles_y = 0, tiles_x = 0;
  int count() const { return tiles_y * tiles_x; }
  int padded() const { return (count() + 3) / 4 * 4; }  // T4: columns of V and M
};
// Tiles covering an out_h x out_w output (= the input's size at stride 1).
WinogradTiles winogradTiles(int out_h, int out_w);

// U[e][ci][co] = (G g_{ci,co} G^T)[e], flattened as ((e * cin) + ci) * cout + co. Throws
// std::invalid_argument unless w is 3x3.
std::vector<float> winogradFilterTransform(const ConvWeights& w);
// U as the sixteen 1x1 layers of the batched product, each in conv2d.comp's blocked layout
// (packConvWeightsBlocked of a 1x1 kernel): batch e starts at e * convOutputBlocks(cout) * cin * 8.
std::vector<float> packWinogradWeightsBlocked(const ConvWeights& w);

// Step 1: V (16 * in.channels x 1 x T4) from the whole of `in`.
Tensor winogradInputTransform(const Tensor& in);
// Step 2: M (16 * cout x 1 x T4) from V and U (winogradFilterTransform), accumulating over ci in
// order, as the shader does.
Tensor winogradBatchedProduct(const Tensor& V, const std::vector<float>& U, int cin, int cout);
// Step 3: out[out_c_offset + co] = epilogue(A^T M A + bias[co] (+ residual[co])) over the
// out_h x out_w output (out's height and width); other channels of out are left untouched.
// residual: ResidualElu only, cout x out_h x out_w.
void winogradOutputTransform(const Tensor& M, const std::vector<float>& bias, Epilogue epilogue,
                             const Tensor* residual, Tensor& out, int out_c_offset = 0);

// The three steps: equal to conv2d(in, w, 1, epilogue, residual, out, out_c_offset) up to
// rounding (tests bound the difference).
void conv3x3Winograd(const Tensor& in, const ConvWeights& w, Epilogue epilogue,
                     const Tensor* residual, Tensor& out, int out_c_offset = 0);

}  // namespace cnnsvo::kernels
