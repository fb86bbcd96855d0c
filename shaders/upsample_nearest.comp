#version 450
// Nearest-neighbour x2 upsampling (2x2 replication). C++ twin: kernels/upsample.cpp.
// Tensors float32 NCHW. One invocation per INPUT element, writing its 2x2 output block at
// channel offset out_c_offset of a (2h x 2w) tensor with out_c_total channels.
// Dispatch: x = ceil(in_w * in_h / local_size_x), y = channels, z = 1.
layout(local_size_x_id = 0, local_size_y = 1, local_size_z = 1) in;

layout(std430, set = 0, binding = 0) readonly buffer Input { float x[]; };
layout(std430, set = 0, binding = 1) writeonly buffer Output { float y[]; };

layout(push_constant) uniform Params {
  int in_w, in_h, channels, in_c_offset;
  int out_c_offset, out_c_total;
} p;

void main() {
  const int idx = int(gl_GlobalInvocationID.x);
  const int c = int(gl_GlobalInvocationID.y);
  if (idx >= p.in_w * p.in_h || c >= p.channels || p.out_c_offset + c >= p.out_c_total) return;
  const int iy = idx / p.in_w;
  const int ix = idx - iy * p.in_w;
  const float v = x[(p.in_c_offset + c) * p.in_w * p.in_h + idx];
  const int ow = 2 * p.in_w;
  const int o = (p.out_c_offset + c) * ow * 2 * p.in_h + 2 * iy * ow + 2 * ix;
  y[o] = v;
  y[o + 1] = v;
  y[o + ow] = v;
  y[o + ow + 1] = v;
}
