#version 450
// Winograd F(2x2, 3x3), step 1: the input transform V = B^T d B of every 4x4 input patch d
// (one per 2x2 output tile, zero padding 1 outside the image). C++ twin:
// kernels/winograd.cpp winogradInputTransform (same terms in the same order).
// Input: channels [in_c_offset, + cin) of a float32 NCHW tensor, read through a texel buffer
// (a branch-free gather on lavapipe, see conv2d.comp). Output V: [16][cin][tiles4], element e
// of channel ci of tile t at (e * cin + ci) * tiles4 + t; tiles4 = tiles rounded up to a
// multiple of 4, the columns t >= tiles written as 0.
// Dispatch: x = ceil(tiles4 / local_size_x), y = cin. One invocation per (column, channel).
layout(local_size_x_id = 0, local_size_y = 1, local_size_z = 1) in;

layout(set = 0, binding = 0) uniform samplerBuffer x;  // R32F view
layout(std430, set = 0, binding = 1) writeonly buffer Transformed { float v[]; };

layout(push_constant) uniform Params {
  int in_w, in_h, cin, in_c_offset;
  int tiles_x, tiles_y, tiles4;
} p;

void main() {
  const int tiles = p.tiles_x * p.tiles_y;
  const int t = int(gl_GlobalInvocationID.x);
  const int ci = int(gl_WorkGroupID.y);
  if (t >= p.tiles4) return;
  const int plane = p.cin * p.tiles4;  // distance between consecutive elements e
  if (t >= tiles) {                    // padding column
    for (int e = 0; e < 16; ++e) v[ci * p.tiles4 + t + e * plane] = 0.0;
    return;
  }
  const int ty = t / p.tiles_x;
  const int tx = t - ty * p.tiles_x;
  const int base = (p.in_c_offset + ci) * p.in_w * p.in_h;

  float d[16];
  for (int r = 0; r < 4; ++r) {
    const int iy = 2 * ty - 1 + r;
    const bool row_inside = iy >= 0 && iy < p.in_h;
    const int row = base + clamp(iy, 0, p.in_h - 1) * p.in_w;
    for (int c = 0; c < 4; ++c) {
      const int ix = 2 * tx - 1 + c;
      const bool inside = row_inside && ix >= 0 && ix < p.in_w;
      // clamped, always-valid load times a 0/1 mask (inputs are finite)
      d[4 * r + c] = texelFetch(x, row + clamp(ix, 0, p.in_w - 1)).r * (inside ? 1.0 : 0.0);
    }
  }
  float b[16];  // B^T d
  for (int c = 0; c < 4; ++c) {
    b[0 + c] = d[0 + c] - d[8 + c];
    b[4 + c] = d[4 + c] + d[8 + c];
    b[8 + c] = d[8 + c] - d[4 + c];
    b[12 + c] = d[4 + c] - d[12 + c];
  }
  int o = ci * p.tiles4 + t;
  for (int r = 0; r < 4; ++r) {
    v[o] = b[4 * r + 0] - b[4 * r + 2];
    v[o + plane] = b[4 * r + 1] + b[4 * r + 2];
    v[o + 2 * plane] = b[4 * r + 2] - b[4 * r + 1];
    v[o + 3 * plane] = b[4 * r + 1] - b[4 * r + 3];
    o += 4 * plane;
  }
}
