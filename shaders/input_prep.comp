#version 450
// Input preparation: 8-bit grey/RGB/BGR image (interleaved, row stride in bytes, packed four
// bytes per uint, little-endian) -> planar RGB float in [0, 1] at the network size, bilinear or
// area resize. C++ twin: kernels/input_prep.cpp (the same taps, weights and summation order).
// One invocation per output pixel, writing its three channels at channel offset out_c_offset
// of an out_c_total x dst_h x dst_w tensor.
// Dispatch: x = ceil(dst_w * dst_h / local_size_x), y = 1, z = 1.
layout(local_size_x_id = 0, local_size_y = 1, local_size_z = 1) in;

layout(std430, set = 0, binding = 0) readonly buffer Source { uint bytes[]; };
layout(std430, set = 0, binding = 1) writeonly buffer Output { float y[]; };

layout(push_constant) uniform Params {
  int src_w, src_h, src_stride, order;  // order: 0 grey, 1 RGB, 2 BGR (kernels::PixelOrder)
  int dst_w, dst_h, out_c_offset, out_c_total;
  int resize_filter;                    // 0 bilinear, 1 area (kernels::ResizeFilter)
  // src / dst per axis, divided on the host as the twin divides: a GPU's division may be off by
  // 2.5 ulp (Vulkan's bound), which moves a floor() boundary and so the taps.
  float scale_x, scale_y;
} p;

const int kMaxTaps = 64;  // per axis: the area box of a 63x shrink

float byteAt(int k) { return float((bytes[k >> 2] >> (8 * (k & 3))) & 0xffu); }

// Taps of output index o along an axis of src source pixels shrunk/grown to dst (the twin's
// axisTaps): first index, count, and weights in w.
void axisTaps(int o, int src, float scale, out int first, out int count, out float w[kMaxTaps]) {
  if (p.resize_filter == 1 && scale >= 1.0) {
    precise float begin = float(o) * scale;
    precise float end = float(o + 1) * scale;
    first = int(floor(begin));
    const int last = min(src - 1, int(ceil(end)) - 1);
    count = 0;
    for (int i = first; i <= last && count < kMaxTaps; ++i) {
      precise float overlap = min(float(i + 1), end) - max(float(i), begin);
      w[count++] = overlap > 0.0 ? overlap / scale : 0.0;
    }
    return;
  }
  precise float f = clamp((float(o) + 0.5) * scale - 0.5, 0.0, float(src - 1));
  first = int(floor(f));
  precise float a = f - float(first);
  w[0] = 1.0 - a;
  w[1] = a;
  count = first + 1 < src ? 2 : 1;
}

void main() {
  const int idx = int(gl_GlobalInvocationID.x);
  if (idx >= p.dst_w * p.dst_h) return;
  const int oy = idx / p.dst_w;
  const int ox = idx - oy * p.dst_w;
  int fy, ny, fx, nx;
  float wy[kMaxTaps], wx[kMaxTaps];
  axisTaps(oy, p.src_h, p.scale_y, fy, ny, wy);
  axisTaps(ox, p.src_w, p.scale_x, fx, nx, wx);
  const int nc = p.order == 0 ? 1 : 3;
  const int plane = p.dst_w * p.dst_h;
  for (int c = 0; c < 3; ++c) {
    const int sc = p.order == 0 ? 0 : (p.order == 1 ? c : 2 - c);
    float sum = 0.0;
    for (int j = 0; j < ny; ++j) {
      const int row = (fy + j) * p.src_stride;
      float row_sum = 0.0;
      for (int i = 0; i < nx; ++i) row_sum += wx[i] * byteAt(row + (fx + i) * nc + sc);
      sum += wy[j] * row_sum;
    }
    y[(p.out_c_offset + c) * plane + idx] = sum / 255.0;
  }
}
