#include "cnnsvo/gpu/ops.hpp"

#include <array>
#include <vector>
#include <stdexcept>

#include "kernels/maxpool.hpp"

namespace cnnsvo::gpu {

namespace {

constexpr std::uint32_t kConvPixelsPerInvocation = 4;  // PX in conv2d.comp
constexpr std::uint32_t kConvTexelBindings = 0b11;     // conv2d.comp reads x and wt by texelFetch

std::uint32_t ceilDiv(std::uint32_t a, std::uint32_t b) { return (a + b - 1) / b; }

std::string shapeOf(const TensorSlice& t) {
  return "channels [" + std::to_string(t.channel_offset) + ", " +
         std::to_string(t.channel_offset + t.count()) + ") of " +
         kernels::shapeString(static_cast<int>(t.channels_total), static_cast<int>(t.height),
                              static_cast<int>(t.width));
}

void validateSlice(const TensorSlice& t, const std::string& op, const char* role) {
  if (!t.buffer) throw std::invalid_argument(op + ": " + role + " has no buffer");
  if (t.height == 0 || t.width == 0 || t.count() == 0 ||
      t.channel_offset + t.count() > t.channels_total)
    throw std::invalid_argument(op + ": " + role + " is " + shapeOf(t));
  const VkDeviceSize need =
      static_cast<VkDeviceSize>(t.channels_total) * t.height * t.width * sizeof(float);
  if (t.buffer.size < need)
    throw std::invalid_argument(op + ": " + role + " buffer has " + std::to_string(t.buffer.size) +
                                " bytes, " + shapeOf(t) + " needs " + std::to_string(need));
}

// Which dispatch order moves fewer bytes when neither tensor stays in cache: output blocks inner
// sweep the weights once per pixel group, pixel groups inner sweep the input once per block.
bool convBlocksInner(const ConvLayer& layer, const TensorSlice& in, std::uint32_t pixel_groups,
                     std::uint32_t blocks) {
  const double weight_bytes = static_cast<double>(layer.weights.size);
  const double input_bytes = static_cast<double>(in.count()) * in.height * in.width * sizeof(float);
  return pixel_groups * weight_bytes < blocks * input_bytes;
}

}  // namespace

ConvLayer uploadConvLayer(BufferAllocator& allocator, const kernels::ConvWeights& w, int stride,
                          kernels::Epilogue epilogue, MemoryKind kind, ConvAlgorithm algorithm) {
  if (w.kernel != 1 && w.kernel != 3 && w.kernel != 7)
    throw std::invalid_argument("uploadConvLayer: kernel " + std::to_string(w.kernel) +
                                " (supported: 1, 3, 7)");
  if (stride != 1 && stride != 2)
    throw std::invalid_argument("uploadConvLayer: stride " + std::to_string(stride) +
                                " (supported: 1, 2)");
  const bool winograd = algorithm == ConvAlgorithm::Winograd;
  if (winograd && !kernels::winogradApplies(w.kernel, stride))
    throw std::invalid_argument("uploadConvLayer: Winograd needs a 3x3 stride-1 convolution, got " +
                                std::to_string(w.kernel) + "x" + std::to_string(w.kernel) +
                                " stride " + std::to_string(stride));
  const auto packed = winograd ? kernels::packWinogradWeightsBlocked(w)
                               : kernels::packConvWeightsBlocked(w);
  const auto bias = kernels::packConvBiasBlocked(w);
  ConvLayer l;
  l.kernel = w.kernel;
  l.stride = stride;
  l.cin = w.cin;
  l.cout = w.cout;
  l.epilogue = epilogue;
  l.algorithm = algorithm;
  l.weights = allocator.allocateFloats(packed.size(), kind);
  l.bias = allocator.allocateFloats(bias.size(), kind);
  allocator.upload(l.weights, packed);
  allocator.upload(l.bias, bias);
  if (winograd) {
    l.zero_bias = allocator.allocateFloats(bias.size(), kind);
    allocator.upload(l.zero_bias, std::vector<float>(bias.size(), 0.0f));
  }
  return l;
}

bool winogradFits(const Context& context, std::uint32_t cin, std::uint32_t cout,
                  std::uint32_t height, std::uint32_t width) {
  // V is written as a storage buffer and read as RGBA32F texels (the product pass's vec4
  // input), M written as a storage buffer and read as R32F texels (the output transform).
  const auto& lim = context.limits();
  const std::size_t v = winogradScratchFloats(cin, height, width);
  const std::size_t m = winogradScratchFloats(cout, height, width);
  return v * sizeof(float) <= lim.maxStorageBufferRange && m * sizeof(float) <= lim.maxStorageBufferRange &&
         v / 4 <= lim.maxTexelBufferElements && m <= lim.maxTexelBufferElements;
}

std::size_t winogradScratchFloats(std::uint32_t channels, std::uint32_t height, std::uint32_t width) {
  const auto tiles = kernels::winogradTiles(static_cast<int>(height), static_cast<int>(width));
  return static_cast<std::size_t>(kernels::kWinogradElements) * channels *
         static_cast<std::size_t>(tiles.padded());
}

Operations::Operations(const Context& context, std::uint32_t local_size)
    : ctx_(context), cache_(context), local_size_(local_size) {
  if (local_size == 0 || local_size > context.limits().maxComputeWorkGroupSize[0] ||
      local_size > context.limits().maxComputeWorkGroupInvocations)
    throw std::invalid_argument("Operations: local size " + std::to_string(local_size) +
                                " outside the device's limits");
}

void Operations::conv2d(CommandSequence& seq, const ConvLayer& layer, const TensorSlice& in,
                        const TensorSlice& out, const TensorSlice* residual, std::string name,
                        const WinogradScratch* scratch) {
  const std::string op = "conv2d " + name;
  validateSlice(in, op, "input");
  validateSlice(out, op, "output");
  if (static_cast<int>(in.count()) != layer.cin)
    throw std::invalid_argument(op + ": input is " + shapeOf(in) + ", the layer expects " +
                                std::to_string(layer.cin) + " channels");
  const auto oh = static_cast<std::uint32_t>(
      kernels::convOutputSize(static_cast<int>(in.height), layer.kernel, layer.stride));
  const auto ow = static_cast<std::uint32_t>(
      kernels::convOutputSize(static_cast<int>(in.width), layer.kernel, layer.stride));
  if (out.height != oh || out.width != ow || static_cast<int>(out.count()) != layer.cout)
    throw std::invalid_argument(op + ": output is " + shapeOf(out) + ", expected " +
                                std::to_string(layer.cout) + " channels of " +
                                std::to_string(oh) + "x" + std::to_string(ow));
  const bool wants_residual = layer.epilogue == kernels::Epilogue::ResidualElu;
  if (wants_residual != (residual != nullptr))
    throw std::invalid_argument(op + ": a residual is given exactly with the residual+elu epilogue");
  if (residual) {
    validateSlice(*residual, op, "residual");
    if (residual->height != oh || residual->width != ow ||
        static_cast<int>(residual->count()) != layer.cout)
      throw std::invalid_argument(op + ": residual is " + shapeOf(*residual) +
                                  ", expected the output's shape");
  }
  if (layer.algorithm == ConvAlgorithm::Direct) {
    conv2dPass(seq, layer, in, out, residual, std::move(name));
    return;
  }
  if (!scratch) throw std::invalid_argument(op + ": a Winograd layer needs scratch");
  conv2dWinograd(seq, layer, in, out, residual, *scratch, name);
}

void Operations::conv2dPass(CommandSequence& seq, const ConvLayer& layer, const TensorSlice& in,
                            const TensorSlice& out, const TensorSlice* residual, std::string name) {
  const std::uint32_t oh = out.height, ow = out.width;
  const std::uint32_t pixel_groups = ceilDiv(ceilDiv(ow, kConvPixelsPerInvocation) * oh, local_size_);
  const auto blocks = static_cast<std::uint32_t>(kernels::convOutputBlocks(layer.cout));
  const bool blocks_inner = conv_order_ == ConvDispatchOrder::Auto
                                ? convBlocksInner(layer, in, pixel_groups, blocks)
                                : conv_order_ == ConvDispatchOrder::BlocksInner;
  // Winograd's product pass is this dispatch with K = 1 and 16 batches (conv2dWinograd).
  const bool batched = layer.algorithm == ConvAlgorithm::Winograd;
  const std::uint32_t kernel = batched ? 1u : static_cast<std::uint32_t>(layer.kernel);
  const std::uint32_t batches = batched ? kernels::kWinogradElements : 1u;
  const std::int32_t wt_batch = batched ? static_cast<std::int32_t>(blocks) * layer.cin * 2 : 0;
  // conv2d.comp's INPUT_VEC4: 1x1 stride 1 over rows of whole texels (every channel plane and
  // pixel group then starts on a texel), the buffer a whole number of texels.
  const bool input_vec4 = kernel == 1 && layer.stride == 1 &&
                          in.width % kConvPixelsPerInvocation == 0 && in.buffer.size % 16 == 0;
  // Winograd's scratch rows are whole texels (conv2dWinograd pads them), so its products always
  // take the vec4 path, the one the tests run batched; the scalar path's batch offsets are never
  // exercised, so a batch is refused there rather than trusted untested.
  if (batched && !input_vec4)
    throw std::logic_error(name + ": a batched convolution needs rows of whole texels (width " +
                           std::to_string(in.width) + ")");
  const ComputePipeline& pipe = cache_.get(PipelineDesc{
      "conv2d", 5, 13 * sizeof(std::int32_t),
      {local_size_, kernel, static_cast<std::uint32_t>(layer.stride),
       static_cast<std::uint32_t>(batched ? kernels::Epilogue::None : layer.epilogue),
       blocks_inner ? 1u : 0u, input_vec4 ? 1u : 0u},
      kConvTexelBindings});
  const std::array<std::int32_t, 13> push{
      static_cast<std::int32_t>(in.width),          static_cast<std::int32_t>(in.height),
      layer.cin,                                    static_cast<std::int32_t>(in.channel_offset),
      static_cast<std::int32_t>(ow),                static_cast<std::int32_t>(oh),
      layer.cout,                                   static_cast<std::int32_t>(out.channel_offset),
      static_cast<std::int32_t>(out.channels_total),
      residual ? static_cast<std::int32_t>(residual->channel_offset) : 0,
      batched ? layer.cin : 0,                      batched ? layer.cout : 0,
      wt_batch};
  const std::array<Binding, 5> bindings{
      Binding{in.buffer, Access::Read, input_vec4 ? TexelFormat::Rgba32Float : TexelFormat::R32Float},
      Binding{layer.weights, Access::Read, TexelFormat::Rgba32Float},
      Binding{batched ? layer.zero_bias : layer.bias, Access::Read},
      Binding{out.buffer, Access::Write},
      // an unused residual binding still needs a buffer: the (small) bias, read-only
      Binding{residual ? residual->buffer : layer.bias, Access::Read}};
  seq.dispatch(pipe, bindings, push.data(), sizeof(push), blocks_inner ? blocks : pixel_groups,
               blocks_inner ? pixel_groups : blocks, batches, std::move(name));
}

void Operations::conv2dWinograd(CommandSequence& seq, const ConvLayer& layer,
                                const TensorSlice& in, const TensorSlice& out,
                                const TensorSlice* residual, const WinogradScratch& scratch,
                                const std::string& name) {
  const auto tiles = kernels::winogradTiles(static_cast<int>(out.height), static_cast<int>(out.width));
  const auto tile_count = static_cast<std::uint32_t>(tiles.count());
  const auto columns = static_cast<std::uint32_t>(tiles.padded());
  const auto cin = static_cast<std::uint32_t>(layer.cin), cout = static_cast<std::uint32_t>(layer.cout);
  const std::uint32_t E = kernels::kWinogradElements;
  // V and M as tensors of 16 * C channels of 1 x tiles: the product pass is a 1x1 convolution.
  // This layer's part of the shared scratch, the ranges its dispatches declare.
  Buffer v = scratch.transformed_input, m = scratch.products;
  const VkDeviceSize v_bytes = winogradScratchFloats(cin, out.height, out.width) * sizeof(float);
  const VkDeviceSize m_bytes = winogradScratchFloats(cout, out.height, out.width) * sizeof(float);
  if (!v || !m || v.size < v_bytes || m.size < m_bytes)
    throw std::invalid_argument("conv2d " + name + ": a Winograd layer needs scratch of " +
                                std::to_string(v_bytes) + " and " + std::to_string(m_bytes) +
                                " bytes");
  v.size = v_bytes;
  m.size = m_bytes;
  const TensorSlice v_slice{v, E * cin, 1, columns, 0, cin};
  const TensorSlice m_slice{m, E * cout, 1, columns, 0, cout};

  {  // 1. input transform
    const ComputePipeline& pipe =
        cache_.get(PipelineDesc{"winograd_input", 2, 7 * sizeof(std::int32_t), {local_size_}, 0b1});
    const std::array<std::int32_t, 7> push{
        static_cast<std::int32_t>(in.width), static_cast<std::int32_t>(in.height),
        layer.cin,                           static_cast<std::int32_t>(in.channel_offset),
        tiles.tiles_x,                       tiles.tiles_y,
        static_cast<std::int32_t>(columns)};
    const std::array<Binding, 2> bindings{Binding{in.buffer, Access::Read, TexelFormat::R32Float},
                                          Binding{v, Access::Write}};
    seq.dispatch(pipe, bindings, push.data(), sizeof(push), ceilDiv(columns, local_size_), cin, 1,
                 name);
  }
  // 2. the sixteen products, one batched dispatch of conv2d.comp
  conv2dPass(seq, layer, v_slice, m_slice, nullptr, name);
  {  // 3. output transform, bias, epilogue
    const ComputePipeline& pipe = cache_.get(PipelineDesc{
        "winograd_output", 4, 9 * sizeof(std::int32_t),
        {local_size_, static_cast<std::uint32_t>(layer.epilogue)}, 0b1});
    const std::array<std::int32_t, 9> push{
        static_cast<std::int32_t>(out.width),          static_cast<std::int32_t>(out.height),
        layer.cout,                                    static_cast<std::int32_t>(out.channel_offset),
        static_cast<std::int32_t>(out.channels_total),
        residual ? static_cast<std::int32_t>(residual->channel_offset) : 0,
        tiles.tiles_x,                                 tiles.tiles_y,
        static_cast<std::int32_t>(columns)};
    const std::array<Binding, 4> bindings{
        Binding{m, Access::Read, TexelFormat::R32Float}, Binding{layer.bias, Access::Read},
        Binding{out.buffer, Access::Write},
        Binding{residual ? residual->buffer : layer.bias, Access::Read}};
    seq.dispatch(pipe, bindings, push.data(), sizeof(push), ceilDiv(tile_count, local_size_), cout,
                 1, name);
  }
}

void Operations::maxpool3x3s2(CommandSequence& seq, const TensorSlice& in, const TensorSlice& out,
                              std::string name) {
  const std::string op = "maxpool " + name;
  validateSlice(in, op, "input");
  validateSlice(out, op, "output");
  const auto oh = static_cast<std::uint32_t>(kernels::maxpoolOutputSize(static_cast<int>(in.height)));
  const auto ow = static_cast<std::uint32_t>(kernels::maxpoolOutputSize(static_cast<int>(in.width)));
  if (out.height != oh || out.width != ow || out.count() != in.count())
    throw std::invalid_argument(op + ": output is " + shapeOf(out) + ", expected " +
                                std::to_string(in.count()) + " channels of " +
                                std::to_string(oh) + "x" + std::to_string(ow));
  const ComputePipeline& pipe =
      cache_.get(PipelineDesc{"maxpool", 2, 8 * sizeof(std::int32_t), {local_size_}});
  const std::array<std::int32_t, 8> push{
      static_cast<std::int32_t>(in.width),        static_cast<std::int32_t>(in.height),
      static_cast<std::int32_t>(in.count()),      static_cast<std::int32_t>(in.channel_offset),
      static_cast<std::int32_t>(ow),              static_cast<std::int32_t>(oh),
      static_cast<std::int32_t>(out.channel_offset), static_cast<std::int32_t>(out.channels_total)};
  const std::array<Binding, 2> bindings{Binding{in.buffer, Access::Read},
                                        Binding{out.buffer, Access::Write}};
  seq.dispatch(pipe, bindings, push.data(), sizeof(push), ceilDiv(ow * oh, local_size_),
               in.count(), 1, std::move(name));
}

void Operations::upsampleNearest2x(CommandSequence& seq, const TensorSlice& in,
                                   const TensorSlice& out, std::string name) {
  const std::string op = "upsample " + name;
  validateSlice(in, op, "input");
  validateSlice(out, op, "output");
  if (out.height != 2 * in.height || out.width != 2 * in.width || out.count() != in.count())
    throw std::invalid_argument(op + ": output is " + shapeOf(out) + ", expected " +
                                std::to_string(in.count()) + " channels of " +
                                std::to_string(2 * in.height) + "x" + std::to_string(2 * in.width));
  const ComputePipeline& pipe =
      cache_.get(PipelineDesc{"upsample_nearest", 2, 6 * sizeof(std::int32_t), {local_size_}});
  const std::array<std::int32_t, 6> push{
      static_cast<std::int32_t>(in.width),          static_cast<std::int32_t>(in.height),
      static_cast<std::int32_t>(in.count()),        static_cast<std::int32_t>(in.channel_offset),
      static_cast<std::int32_t>(out.channel_offset), static_cast<std::int32_t>(out.channels_total)};
  const std::array<Binding, 2> bindings{Binding{in.buffer, Access::Read},
                                        Binding{out.buffer, Access::Write}};
  seq.dispatch(pipe, bindings, push.data(), sizeof(push), ceilDiv(in.width * in.height, local_size_),
               in.count(), 1, std::move(name));
}

void Operations::prepareInput(CommandSequence& seq, const Buffer& image_bytes, int width,
                              int height, std::size_t stride, kernels::PixelOrder order,
                              kernels::ResizeFilter filter, const TensorSlice& out,
                              std::string name) {
  const std::string op = "input preparation " + name;
  // The shader reads the bytes through the same view the twin takes; a null data pointer only
  // stands for "somewhere in the buffer" here.
  static const std::uint8_t kAny = 0;
  kernels::validateImage(kernels::ImageU8View{&kAny, width, height, stride, order});
  validateSlice(out, op, "output");
  if (out.count() != 3)
    throw std::invalid_argument(op + ": output is " + shapeOf(out) + ", expected 3 channels");
  const std::size_t channels = order == kernels::PixelOrder::Grey ? 1 : 3;
  const std::size_t need = (static_cast<std::size_t>(height) - 1) * stride +
                           static_cast<std::size_t>(width) * channels;
  if (!image_bytes || image_bytes.size < need)
    throw std::invalid_argument(op + ": image buffer has " + std::to_string(image_bytes.size) +
                                " bytes, a " + std::to_string(width) + "x" +
                                std::to_string(height) + " image needs " + std::to_string(need));
  constexpr int kMaxTaps = 64;  // kMaxTaps in input_prep.comp
  if (kernels::resizeTaps(width, static_cast<int>(out.width), filter) > kMaxTaps ||
      kernels::resizeTaps(height, static_cast<int>(out.height), filter) > kMaxTaps)
    throw std::invalid_argument(op + ": shrinking " + std::to_string(width) + "x" +
                                std::to_string(height) + " to " + std::to_string(out.width) + "x" +
                                std::to_string(out.height) + " needs more than 64 taps per axis");
  struct Push {  // input_prep.comp's Params
    std::array<std::int32_t, 9> sizes;
    float scale_x, scale_y;  // as kernels/input_prep.cpp computes them
  };
  static_assert(sizeof(Push) == 11 * 4);
  const Push push{{width, height, static_cast<std::int32_t>(stride), static_cast<std::int32_t>(order),
                   static_cast<std::int32_t>(out.width), static_cast<std::int32_t>(out.height),
                   static_cast<std::int32_t>(out.channel_offset), static_cast<std::int32_t>(out.channels_total),
                   static_cast<std::int32_t>(filter)},
                  float(width) / float(out.width),
                  float(height) / float(out.height)};
  const ComputePipeline& pipe = cache_.get(PipelineDesc{"input_prep", 2, sizeof(Push), {local_size_}});
  const std::array<Binding, 2> bindings{Binding{image_bytes, Access::Read},
                                        Binding{out.buffer, Access::Write}};
  seq.dispatch(pipe, bindings, &push, sizeof(push),
               ceilDiv(out.width * out.height, local_size_), 1, 1, std::move(name));
}

}  // namespace cnnsvo::gpu
