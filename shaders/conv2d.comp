#version 450
// 2-D convolution, monodepth style: explicit zero padding PAD = (K - 1) / 2 on every side, then
// a VALID convolution with stride S; bias; fused epilogue. C++ twin: kernels/conv2d.cpp.
//
// Tensors are float32 NCHW ([channels][height][width], contiguous). Weights use the blocked
// layout of kernels::packConvWeightsBlocked: [cout/8][K][K][cin][8] (two vec4 per (ky,kx,ci)).
// Register blocking, no shared memory (barriers are expensive on lavapipe): one invocation
// computes 8 output channels (one block) x 4 consecutive output pixels of one row. The block
// index comes from gl_WorkGroupID.y so every invocation of a workgroup reads the same weights.
// Input and weights are read through uniform texel buffers (texelFetch): lavapipe turns a
// storage-buffer load into a loop over the SIMD lanes with a branch per lane, a texel fetch into
// a branch-free gather (1.25-1.45x faster network; docs/BENCHMARKS.md), and on discrete GPUs
// the texture path is a cached read-only path. The zero padding is a clamped, always-valid load
// times a 0/1 mask (1.7x faster on lavapipe than a conditional load), which assumes finite
// inputs.
// Dispatch: pixel groups ceil(ceil(out_w / 4) * out_h / local_size_x) and output blocks
// ceil(cout / 8); BLOCKS_INNER = 0: x = pixel groups, y = blocks; 1: x = blocks, y = pixel
// groups. Workgroups run in x-fastest order, so the dimension in x shares the other's data:
// blocks inner re-read one pixel group's input from cache while sweeping the weights (the 1x1
// layers of the encoder, whose input is large and weights small), pixel groups inner re-read one
// block's weights (the decoder's 3x3 layers over concatenations: weights of tens of MB).
// The output is written at channel offset out_c_offset of a tensor with out_c_total channels
// (free concatenation); the residual (EPILOGUE 3) is read at channel offset res_c_offset of a
// tensor with the output's height and width.
// Batches (gl_WorkGroupID.z = z): independent convolutions with the same shape, batch z reading
// input channels shifted by z * in_batch_c, weights by z * wt_batch texels and writing output
// channels shifted by z * out_batch_c. Winograd's sixteen 1x1 products (winograd.hpp) are one
// such dispatch; an ordinary convolution is batch 0 alone.
layout(local_size_x_id = 0, local_size_y = 1, local_size_z = 1) in;
layout(constant_id = 1) const int K = 3;         // kernel size (1, 3, 7)
layout(constant_id = 2) const int S = 1;         // stride (1, 2)
layout(constant_id = 3) const int EPILOGUE = 0;  // 0 none, 1 elu, 2 0.3*sigmoid, 3 residual+elu
layout(constant_id = 4) const int BLOCKS_INNER = 0;  // output blocks along x (see above)
// 1: a 1x1 stride-1 convolution over rows of a multiple of 4 pixels, its input viewed as
// RGBA32F: an invocation's 4 pixels of one channel are one aligned texel, one fetch instead of
// four (on lavapipe each fetch costs far more than the 8 multiply-adds it feeds).
layout(constant_id = 5) const int INPUT_VEC4 = 0;
const int PAD = (K - 1) / 2;
const int PX = 4;  // output pixels per invocation (along x)

layout(set = 0, binding = 0) uniform samplerBuffer x;   // R32F view (RGBA32F: INPUT_VEC4)
layout(set = 0, binding = 1) uniform samplerBuffer wt;  // RGBA32F view
layout(std430, set = 0, binding = 2) readonly buffer Bias { vec4 bias[]; };
layout(std430, set = 0, binding = 3) writeonly buffer Output { float y[]; };
layout(std430, set = 0, binding = 4) readonly buffer Residual { float res[]; };

layout(push_constant) uniform Params {
  int in_w, in_h, cin, in_c_offset;
  int out_w, out_h, cout, out_c_offset, out_c_total;
  int res_c_offset;
  int in_batch_c, out_batch_c, wt_batch;
} p;

// Output channel co (of this batch) at pixel pix: the residual, the epilogue, the store; nothing
// for the padding channels of the last block.
void store(int co, int pix, int out_c, int out_plane, float r) {
  if (co >= p.cout || out_c + co >= p.out_c_total) return;
  if (EPILOGUE == 3) r += res[(p.res_c_offset + co) * out_plane + pix];
  if (EPILOGUE == 1 || EPILOGUE == 3) {
    r = r > 0.0 ? r : exp(r) - 1.0;
  } else if (EPILOGUE == 2) {
    r = 0.3 / (1.0 + exp(-r));
  }
  y[(out_c + co) * out_plane + pix] = r;
}

void main() {
  const int xgroups = (p.out_w + PX - 1) / PX;
  const int group = int(BLOCKS_INNER != 0 ? gl_WorkGroupID.y : gl_WorkGroupID.x);
  const int blk = int(BLOCKS_INNER != 0 ? gl_WorkGroupID.x : gl_WorkGroupID.y);  // uniform
  const int idx = group * int(gl_WorkGroupSize.x) + int(gl_LocalInvocationID.x);
  if (idx >= xgroups * p.out_h) return;
  const int oy = idx / xgroups;
  const int ox0 = (idx - oy * xgroups) * PX;
  const int plane = p.in_w * p.in_h;
  const int z = int(gl_WorkGroupID.z);
  const int in_base = (p.in_c_offset + z * p.in_batch_c) * plane;
  const int out_c = p.out_c_offset + z * p.out_batch_c;  // this batch's first output channel

  vec4 acc0[PX];
  vec4 acc1[PX];
  for (int j = 0; j < PX; ++j) {
    acc0[j] = vec4(0.0);
    acc1[j] = vec4(0.0);
  }

  if (INPUT_VEC4 != 0) {
    int off4 = (in_base + oy * p.in_w + ox0) / 4;
    const int plane4 = plane / 4;
    int wi = z * p.wt_batch + blk * p.cin * 2;
    for (int ci = 0; ci < p.cin; ++ci) {
      const vec4 w0 = texelFetch(wt, wi);
      const vec4 w1 = texelFetch(wt, wi + 1);
      wi += 2;
      const vec4 v = texelFetch(x, off4);
      off4 += plane4;
      acc0[0] += v.x * w0;
      acc1[0] += v.x * w1;
      acc0[1] += v.y * w0;
      acc1[1] += v.y * w1;
      acc0[2] += v.z * w0;
      acc1[2] += v.z * w1;
      acc0[3] += v.w * w0;
      acc1[3] += v.w * w1;
    }
  } else {
    for (int ky = 0; ky < K; ++ky) {
      const int iy = oy * S - PAD + ky;
      if (iy < 0 || iy >= p.in_h) continue;  // zero padding row
      const int row = in_base + iy * p.in_w;
      for (int kx = 0; kx < K; ++kx) {
        int off[PX];
        float m[PX];  // 1 inside the image, 0 in the zero padding
        for (int j = 0; j < PX; ++j) {
          const int ix = (ox0 + j) * S - PAD + kx;
          m[j] = (ix >= 0 && ix < p.in_w) ? 1.0 : 0.0;
          off[j] = row + clamp(ix, 0, p.in_w - 1);  // always a valid address; masked below
        }
        int wi = z * p.wt_batch + ((blk * K + ky) * K + kx) * p.cin * 2;
        for (int ci = 0; ci < p.cin; ++ci) {
          const vec4 w0 = texelFetch(wt, wi);
          const vec4 w1 = texelFetch(wt, wi + 1);
          wi += 2;
          for (int j = 0; j < PX; ++j) {
            const float v = texelFetch(x, off[j]).r * m[j];  // inputs are finite
            off[j] += plane;
            acc0[j] += v * w0;
            acc1[j] += v * w1;
          }
        }
      }
    }
  }

  // Every index below is a constant after unrolling: an array indexed by a loop variable that
  // survives (a loop with a break is not unrolled) becomes per-lane stack stores on lavapipe.
  const vec4 b0 = bias[2 * blk];
  const vec4 b1 = bias[2 * blk + 1];
  const int out_plane = p.out_w * p.out_h;
  for (int j = 0; j < PX; ++j) {
    const int ox = ox0 + j;
    if (ox < p.out_w) {
      const vec4 v0 = acc0[j] + b0;
      const vec4 v1 = acc1[j] + b1;
      const int pix = oy * p.out_w + ox;
      const int co = blk * 8;
      store(co + 0, pix, out_c, out_plane, v0.x);
      store(co + 1, pix, out_c, out_plane, v0.y);
      store(co + 2, pix, out_c, out_plane, v0.z);
      store(co + 3, pix, out_c, out_plane, v0.w);
      store(co + 4, pix, out_c, out_plane, v1.x);
      store(co + 5, pix, out_c, out_plane, v1.y);
      store(co + 6, pix, out_c, out_plane, v1.z);
      store(co + 7, pix, out_c, out_plane, v1.w);
    }
  }
}
