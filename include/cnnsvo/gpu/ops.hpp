#pragma once
// Recording of the network operations (shaders/*.comp) into a CommandSequence. Each operation
// is the GPU twin of a kernels/ function and takes the same shapes; see those headers for the
// exact semantics (padding, output sizes, epilogues).
//
// Tensors are float32 NCHW ([channels][height][width], contiguous; kernels/tensor.hpp). Every
// operation reads a channel slice of its input and writes a channel slice of its output, so a
// concatenation [a, b] is one buffer into which the producer of a writes channels [0, Ca) and
// the producer of b writes [Ca, Ca + Cb): no copy.
#include <cstdint>
#include <string>

#include "cnnsvo/gpu/buffer.hpp"
#include "cnnsvo/gpu/command.hpp"
#include "cnnsvo/gpu/pipeline.hpp"
#include "kernels/conv2d.hpp"
#include "kernels/input_prep.hpp"
#include "kernels/winograd.hpp"

namespace cnnsvo::gpu {

// Channels [channel_offset, channel_offset + channels) of a channels_total x height x width
// tensor stored at the start of `buffer`.
struct TensorSlice {
  Buffer buffer;
  std::uint32_t channels_total = 0, height = 0, width = 0;
  std::uint32_t channel_offset = 0;
  std::uint32_t channels = 0;  // 0: all channels from channel_offset on

  std::uint32_t count() const { return channels ? channels : channels_total - channel_offset; }
  // The whole tensor c x h x w in `b`.
  static TensorSlice whole(const Buffer& b, std::uint32_t c, std::uint32_t h, std::uint32_t w) {
    return TensorSlice{b, c, h, w, 0, 0};
  }
};

// How a convolution is computed: Direct (conv2d.comp, any kernel and stride) or Winograd
// F(2x2, 3x3) (3x3 stride 1 only; kernels/winograd.hpp): input transform, sixteen batched 1x1
// products in conv2d.comp, output transform; 2.25x fewer multiply-accumulates.
enum class ConvAlgorithm { Direct, Winograd };

// A convolution's weights on the device with its fixed stride and epilogue. Direct: weights in
// the blocked layout of kernels::packConvWeightsBlocked. Winograd: the transformed filters of
// kernels::packWinogradWeightsBlocked, and zero_bias for the product pass (the bias is added
// after the output transform).
struct ConvLayer {
  int kernel = 0, stride = 1, cin = 0, cout = 0;
  kernels::Epilogue epilogue = kernels::Epilogue::None;
  ConvAlgorithm algorithm = ConvAlgorithm::Direct;
  Buffer weights, bias, zero_bias;
};
// Winograd for a kernel other than 3x3 stride 1 is std::invalid_argument.
ConvLayer uploadConvLayer(BufferAllocator& allocator, const kernels::ConvWeights& w, int stride,
                          kernels::Epilogue epilogue,
                          MemoryKind kind = MemoryKind::DeviceLocal,
                          ConvAlgorithm algorithm = ConvAlgorithm::Direct);

// Where a Winograd convolution keeps its transformed input V (16 * cin x tiles floats) and its
// products M (16 * cout x tiles); reused by every layer of a recording (the command sequence
// orders the reuse with barriers). winogradScratchFloats gives either size.
struct WinogradScratch {
  Buffer transformed_input, products;
};
std::size_t winogradScratchFloats(std::uint32_t channels, std::uint32_t height, std::uint32_t width);
// Whether a Winograd layer of this shape (output height x width) stays within the device's
// buffer limits (maxStorageBufferRange, maxTexelBufferElements): its V and M are about 4x its
// input and output, so a large input size can pass them where the direct path does not.
bool winogradFits(const Context& context, std::uint32_t cin, std::uint32_t cout,
                  std::uint32_t height, std::uint32_t width);

// The order in which a convolution's workgroups run (conv2d.comp, BLOCKS_INNER): Auto picks,
// per layer, the one that moves fewer bytes; the forced orders exist for tests and experiments.
enum class ConvDispatchOrder { Auto, PixelGroupsInner, BlocksInner };

class Operations {
 public:
  // local_size: invocations per workgroup (specialization constant 0 of every shader).
  explicit Operations(const Context& context, std::uint32_t local_size = 64);

  // out = epilogue(conv(in) + bias [+ residual]); in.count() == cin, out.count() == cout,
  // out is convOutputSize(...) of in; residual (ResidualElu only) has out's height/width and
  // cout channels. A Winograd layer needs `scratch` with room for this layer and records three
  // dispatches, all named `name`. Shapes are checked (std::invalid_argument).
  void conv2d(CommandSequence& seq, const ConvLayer& layer, const TensorSlice& in,
              const TensorSlice& out, const TensorSlice* residual, std::string name,
              const WinogradScratch* scratch = nullptr);
  void maxpool3x3s2(CommandSequence& seq, const TensorSlice& in, const TensorSlice& out,
                    std::string name);
  void upsampleNearest2x(CommandSequence& seq, const TensorSlice& in, const TensorSlice& out,
                         std::string name);
  // out (3 channels) = kernels::prepareInput of the 8-bit image held in `image_bytes` (rows of
  // `stride` bytes from the buffer's first byte, see kernels/input_prep.hpp). A shrink whose
  // area box needs more than the shader's 64 taps per axis is rejected.
  void prepareInput(CommandSequence& seq, const Buffer& image_bytes, int width, int height,
                    std::size_t stride, kernels::PixelOrder order, kernels::ResizeFilter filter,
                    const TensorSlice& out, std::string name);

  void setConvDispatchOrder(ConvDispatchOrder order) { conv_order_ = order; }
  PipelineCache& pipelines() { return cache_; }
  std::uint32_t localSize() const { return local_size_; }

 private:
  // One dispatch of conv2d.comp: a Direct layer's convolution, or a Winograd layer's products
  // pass over its transformed tiles (called by conv2dWinograd).
  void conv2dPass(CommandSequence& seq, const ConvLayer& layer, const TensorSlice& in,
                  const TensorSlice& out, const TensorSlice* residual, std::string name);
  void conv2dWinograd(CommandSequence& seq, const ConvLayer& layer, const TensorSlice& in,
                      const TensorSlice& out, const TensorSlice* residual,
                      const WinogradScratch& scratch, const std::string& name);

  const Context& ctx_;
  PipelineCache cache_;
  std::uint32_t local_size_;
  ConvDispatchOrder conv_order_ = ConvDispatchOrder::Auto;
};

}  // namespace cnnsvo::gpu
