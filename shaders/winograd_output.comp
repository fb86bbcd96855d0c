#version 450
// Winograd F(2x2, 3x3), step 3: the output transform y = A^T m A of every tile's 16 products
// (step 2, the batched 1x1 pass of conv2d.comp), plus bias, then the fused epilogue of
// conv2d.comp (none, elu, 0.3*sigmoid, residual+elu). C++ twin: kernels/winograd.cpp
// winogradOutputTransform (same terms in the same order).
// Input M: [16][cout][tiles4] through a texel buffer (tiles4: tiles rounded up to a multiple of
// 4; the padding columns are not read); output: channels [out_c_offset, + cout) of
// an out_c_total x out_h x out_w tensor (free concatenation); residual: channels
// [res_c_offset, + cout) of a tensor with the output's height and width.
// Dispatch: x = ceil(tiles / local_size_x), y = cout. One invocation per (tile, channel).
layout(local_size_x_id = 0, local_size_y = 1, local_size_z = 1) in;
layout(constant_id = 1) const int EPILOGUE = 0;  // 0 none, 1 elu, 2 0.3*sigmoid, 3 residual+elu

layout(set = 0, binding = 0) uniform samplerBuffer m;  // R32F view
layout(std430, set = 0, binding = 1) readonly buffer Bias { float bias[]; };
layout(std430, set = 0, binding = 2) writeonly buffer Output { float y[]; };
layout(std430, set = 0, binding = 3) readonly buffer Residual { float res[]; };

layout(push_constant) uniform Params {
  int out_w, out_h, cout, out_c_offset, out_c_total;
  int res_c_offset;
  int tiles_x, tiles_y, tiles4;
} p;

// Output (co, oy, ox): the residual, the epilogue, the store; nothing outside the image (the
// last tiles of an odd size).
void store(int co, int oy, int ox, int out_plane, float v) {
  if (oy >= p.out_h || ox >= p.out_w) return;
  const int pix = oy * p.out_w + ox;
  if (EPILOGUE == 3) v += res[(p.res_c_offset + co) * out_plane + pix];
  if (EPILOGUE == 1 || EPILOGUE == 3) {
    v = v > 0.0 ? v : exp(v) - 1.0;
  } else if (EPILOGUE == 2) {
    v = 0.3 / (1.0 + exp(-v));
  }
  y[(p.out_c_offset + co) * out_plane + pix] = v;
}

void main() {
  const int tiles = p.tiles_x * p.tiles_y;
  const int t = int(gl_GlobalInvocationID.x);
  const int co = int(gl_WorkGroupID.y);
  if (t >= tiles || p.out_c_offset + co >= p.out_c_total) return;
  const int ty = t / p.tiles_x;
  const int tx = t - ty * p.tiles_x;

  const int plane = p.cout * p.tiles4;  // distance between consecutive elements e
  float a[8];  // A^T m
  for (int c = 0; c < 4; ++c) {
    const int i = c * plane + co * p.tiles4 + t;
    const float m0 = texelFetch(m, i).r, m1 = texelFetch(m, i + 4 * plane).r;
    const float m2 = texelFetch(m, i + 8 * plane).r, m3 = texelFetch(m, i + 12 * plane).r;
    a[0 + c] = m0 + m1 + m2;
    a[4 + c] = m1 - m2 - m3;
  }
  // Constant indices only (see conv2d.comp's epilogue): no array indexed by a surviving loop.
  const float b = bias[co];
  const int out_plane = p.out_w * p.out_h;
  const int oy = 2 * ty, ox = 2 * tx;
  store(co, oy, ox, out_plane, a[0] + a[1] + a[2] + b);
  store(co, oy, ox + 1, out_plane, a[1] - a[2] - a[3] + b);
  store(co, oy + 1, ox, out_plane, a[4] + a[5] + a[6] + b);
  store(co, oy + 1, ox + 1, out_plane, a[5] - a[6] - a[7] + b);
}
