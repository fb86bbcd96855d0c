#version 450
// 3x3 max-pool, stride 2, explicit ZERO padding of 1 (monodepth: tf.pad then max_pool VALID):
// a window that overlaps the border takes max(0, ...). C++ twin: kernels/maxpool.cpp.
// Tensors float32 NCHW. One invocation per output element.
// Dispatch: x = ceil(out_w * out_h / local_size_x), y = channels, z = 1.
layout(local_size_x_id = 0, local_size_y = 1, local_size_z = 1) in;

layout(std430, set = 0, binding = 0) readonly buffer Input { float x[]; };
layout(std430, set = 0, binding = 1) writeonly buffer Output { float y[]; };

layout(push_constant) uniform Params {
  int in_w, in_h, channels, in_c_offset;
  int out_w, out_h, out_c_offset, out_c_total;
} p;

void main() {
  const int idx = int(gl_GlobalInvocationID.x);
  const int c = int(gl_GlobalInvocationID.y);
  if (idx >= p.out_w * p.out_h || c >= p.channels || p.out_c_offset + c >= p.out_c_total) return;
  const int oy = idx / p.out_w;
  const int ox = idx - oy * p.out_w;
  const int base = (p.in_c_offset + c) * p.in_w * p.in_h;
  float m = -3.402823466e38;
  bool padded = false;
  for (int dy = 0; dy < 3; ++dy) {
    const int iy = oy * 2 - 1 + dy;
    for (int dx = 0; dx < 3; ++dx) {
      const int ix = ox * 2 - 1 + dx;
      if (iy < 0 || iy >= p.in_h || ix < 0 || ix >= p.in_w) {
        padded = true;
      } else {
        m = max(m, x[base + iy * p.in_w + ix]);
      }
    }
  }
  if (padded) m = max(m, 0.0);
  y[(p.out_c_offset + c) * p.out_w * p.out_h + idx] = m;
}
