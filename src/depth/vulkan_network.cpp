#include "cnnsvo/depth/vulkan_network.hpp"

#include <algorithm>
#include <stdexcept>

namespace cnnsvo::depth {

namespace {
// Winograd's transforms cost in proportion to cin + cout per pixel, its savings to cin * cout:
// with few output channels (the decoder's full-resolution layers, 16, and the 2-channel
// disparity heads, which also fill only a quarter of conv2d.comp's 8-channel block) the direct
// convolution is faster. Measured on lavapipe (docs/BENCHMARKS.md, eighteenth session):
// cout 2 and 16 lose (1.2-1.9x slower), cout 32 breaks even or wins, 64 and more win.
constexpr int kWinogradMinOutputChannels = 32;

bool usesWinograd(const Op& op, const NetworkGraph& graph, gpu::ConvAlgorithm conv3x3,
                  const gpu::Context& context) {
  if (op.kind != OpKind::Conv || conv3x3 != gpu::ConvAlgorithm::Winograd ||
      !kernels::winogradApplies(op.kernel, op.stride))
    return false;
  const TensorShape& in = graph.tensors[size_t(op.inputs.front())];
  const TensorShape& out = graph.tensors[size_t(op.output)];
  return out.channels >= kWinogradMinOutputChannels &&
         gpu::winogradFits(context, std::uint32_t(in.channels), std::uint32_t(out.channels),
                           std::uint32_t(out.height), std::uint32_t(out.width));
}

// Every executed op (a Winograd convolution three times) plus the input preparation.
std::uint32_t dispatchesNeeded(const NetworkGraph& graph, gpu::ConvAlgorithm conv3x3,
                               const gpu::Context& context) {
  std::uint32_t n = 1;
  for (const Op* op : executedOps(graph)) n += usesWinograd(*op, graph, conv3x3, context) ? 3 : 1;
  return n;
}

// Validation runs before the member initializers that touch the device, so a bad file costs
// nothing on the GPU: it is the first thing the constructor evaluates.
NetworkGraph validated(NetworkGraph graph, const NetworkWeights& weights,
                       const std::string& source) {
  validateWeights(weights, graph, source);
  return graph;
}
}  // namespace

VulkanDisparityNetwork::VulkanDisparityNetwork(const gpu::Context& context, NetworkGraph graph,
                                               const NetworkWeights& weights,
                                               const std::string& source,
                                               gpu::ConvAlgorithm conv3x3,
                                               const gpu::AllocatorOptions& memory)
    : ctx_(context),
      graph_(validated(std::move(graph), weights, source)),
      placement_(placeTensors(graph_)),
      allocator_(context, memory),
      ops_(context),
      sequence_(context, dispatchesNeeded(graph_, conv3x3, context)),
      conv3x3_(conv3x3) {
  uploadWeights(weights);
  allocateTensors();
  record(std::nullopt);
}

std::string VulkanDisparityNetwork::describe() const {
  return "monodepth ResNet50 on Vulkan (" + ctx_.deviceInfo().name + ")";
}
int VulkanDisparityNetwork::inputWidth() const {
  return graph_.tensors[size_t(graph_.input)].width;
}
int VulkanDisparityNetwork::inputHeight() const {
  return graph_.tensors[size_t(graph_.input)].height;
}

void VulkanDisparityNetwork::uploadWeights(const NetworkWeights& weights) {
  // One op at a time: the float copy in ConvWeights and the blocked packing are transient, so
  // the host holds at most one layer twice (the largest is 28 MB) besides `weights`.
  layers_.resize(graph_.ops.size());
  for (size_t i = 0; i < graph_.ops.size(); ++i) {
    const Op& op = graph_.ops[i];
    if (op.kind != OpKind::Conv) continue;
    layers_[i] = gpu::uploadConvLayer(
        allocator_, convolutionWeights(op, graph_, weights), op.stride, op.epilogue,
        gpu::MemoryKind::DeviceLocal,
        usesWinograd(op, graph_, conv3x3_, ctx_) ? gpu::ConvAlgorithm::Winograd
                                           : gpu::ConvAlgorithm::Direct);
  }
}

void VulkanDisparityNetwork::allocateTensors() {
  storage_.resize(graph_.tensors.size());
  for (size_t t = 0; t < graph_.tensors.size(); ++t)
    if (placement_[t].isStorage(int(t)))
      storage_[t] = allocator_.allocateFloats(size_t(graph_.tensors[t].elements()));
  // One scratch pair, as large as the largest Winograd layer needs.
  std::size_t v_floats = 0, m_floats = 0;
  for (size_t i = 0; i < graph_.ops.size(); ++i) {
    if (layers_[i].algorithm != gpu::ConvAlgorithm::Winograd) continue;  // as uploaded
    const Op& op = graph_.ops[i];
    const TensorShape& in = graph_.tensors[size_t(op.inputs.front())];
    const TensorShape& out = graph_.tensors[size_t(op.output)];
    v_floats = std::max(v_floats, gpu::winogradScratchFloats(std::uint32_t(in.channels),
                                                             std::uint32_t(out.height),
                                                             std::uint32_t(out.width)));
    m_floats = std::max(m_floats, gpu::winogradScratchFloats(std::uint32_t(out.channels),
                                                             std::uint32_t(out.height),
                                                             std::uint32_t(out.width)));
  }
  if (v_floats > 0)
    winograd_scratch_ = {allocator_.allocateFloats(v_floats), allocator_.allocateFloats(m_floats)};
}

gpu::TensorSlice VulkanDisparityNetwork::slice(int id) const {
  const TensorPlacement& p = placement_[size_t(id)];
  const TensorShape& storage = graph_.tensors[size_t(p.storage)];
  return gpu::TensorSlice{
      storage_[size_t(p.storage)],     std::uint32_t(storage.channels),
      std::uint32_t(storage.height),   std::uint32_t(storage.width),
      std::uint32_t(p.channel_offset), std::uint32_t(graph_.tensors[size_t(id)].channels)};
}

// Channels [channel, channel + channels) of tensor `id` as a Buffer range of its own (for the
// host transfers, which start at a Buffer's first byte).
gpu::Buffer VulkanDisparityNetwork::channelRange(int id, int channel, int channels) const {
  const TensorPlacement& p = placement_[size_t(id)];
  const TensorShape& s = graph_.tensors[size_t(id)];
  const VkDeviceSize plane_bytes = VkDeviceSize(s.height) * s.width * sizeof(float);
  gpu::Buffer b = storage_[size_t(p.storage)];
  const VkDeviceSize skip = VkDeviceSize(p.channel_offset + channel) * plane_bytes;
  b.offset += skip;
  b.size = VkDeviceSize(channels) * plane_bytes;
  if (b.mapped) b.mapped = static_cast<char*>(b.mapped) + skip;
  return b;
}

void VulkanDisparityNetwork::record(const std::optional<ImageLayout>& image) {
  // Incomplete until end(): a recording that throws half way (an image the input preparation
  // refuses) leaves none, and the next run records again whatever its layout.
  recording_complete_ = false;
  sequence_.begin();
  flops_.clear();
  if (image) {
    ops_.prepareInput(sequence_, image_bytes_, image->width, image->height, image->stride,
                      image->order, image->filter, slice(graph_.input), "prepare_input");
    flops_.push_back(0.0);
  }
  for (size_t i = 0; i < graph_.ops.size(); ++i) recordOp(graph_.ops[i], i);
  sequence_.end();
  recorded_image_ = image;
  recording_complete_ = true;
}

void VulkanDisparityNetwork::recordOp(const Op& op, std::size_t index) {
  const gpu::TensorSlice in = slice(op.inputs.front()), out = slice(op.output);
  switch (op.kind) {
    case OpKind::Conv: {
      const gpu::TensorSlice residual = op.residual >= 0 ? slice(op.residual) : gpu::TensorSlice{};
      ops_.conv2d(sequence_, layers_[index], in, out, op.residual >= 0 ? &residual : nullptr,
                  timingName(op), &winograd_scratch_);
      break;
    }
    case OpKind::MaxPool:
      ops_.maxpool3x3s2(sequence_, in, out, timingName(op));
      break;
    case OpKind::UpsampleNearest:
      ops_.upsampleNearest2x(sequence_, in, out, timingName(op));
      break;
    case OpKind::Concat:
      return;  // free: its inputs' producers write into its slices
  }
  flops_.push_back(opFlops(op, graph_));
}

std::vector<float> VulkanDisparityNetwork::disparity(const std::vector<float>& rgb) {
  const TensorShape& in = graph_.tensors[size_t(graph_.input)];
  if (rgb.size() != size_t(in.elements()))
    throw std::invalid_argument("VulkanDisparityNetwork: input has " + std::to_string(rgb.size()) +
                                " values, expected 3 x " + std::to_string(in.height) + " x " +
                                std::to_string(in.width));
  if (!recording_complete_ || recorded_image_) record(std::nullopt);
  allocator_.upload(storage_[size_t(graph_.input)], rgb);
  sequence_.submit();
  return downloadDisparity();
}

std::vector<float> VulkanDisparityNetwork::disparityFromImage(const kernels::ImageU8View& image,
                                                              kernels::ResizeFilter filter) {
  kernels::validateImage(image);
  const std::size_t bytes = (std::size_t(image.height) - 1) * image.stride +
                            std::size_t(image.width) * std::size_t(image.channels());
  const ImageLayout layout{image.width, image.height, image.stride, image.order, filter};
  if (!recording_complete_ || recorded_image_ != layout) {
    // The bump allocator frees nothing before destruction: grow only (a camera keeps its size).
    if (image_bytes_.size < bytes)
      image_bytes_ = allocator_.allocate(bytes, gpu::MemoryKind::HostVisible);
    record(layout);
  }
  allocator_.upload(image_bytes_, image.data, bytes);
  sequence_.submit();
  return downloadDisparity();
}

std::vector<float> VulkanDisparityNetwork::downloadDisparity() const {
  const gpu::Buffer disp1_channel0 = channelRange(graph_.disp1, 0, 1);
  std::vector<float> disp(disp1_channel0.floats());
  allocator_.download(disp1_channel0, disp.data(), disp.size() * sizeof(float));
  return disp;
}

std::vector<LayerTiming> VulkanDisparityNetwork::timings() const {
  // An op's dispatches are consecutive and share its name (ops' names are unique).
  std::vector<LayerTiming> out;
  for (const gpu::DispatchTiming& t : sequence_.timings()) {
    if (!out.empty() && out.back().name == t.name) {
      out.back().ms += t.ms;
      continue;
    }
    out.push_back({t.name, t.ms, flops_.at(out.size())});
  }
  return out;
}

std::vector<float> VulkanDisparityNetwork::downloadTensor(int id) const {
  if (id < 0 || size_t(id) >= graph_.tensors.size())
    throw std::out_of_range("VulkanDisparityNetwork::downloadTensor: no tensor " +
                            std::to_string(id));
  const gpu::Buffer range = channelRange(id, 0, graph_.tensors[size_t(id)].channels);
  std::vector<float> values(range.floats());
  allocator_.download(range, values.data(), values.size() * sizeof(float));
  return values;
}

void VulkanDisparityNetwork::fillActivations(float value) {
  std::vector<gpu::Buffer> buffers = storage_;
  buffers.push_back(winograd_scratch_.transformed_input);
  buffers.push_back(winograd_scratch_.products);
  for (const gpu::Buffer& b : buffers)
    if (b) allocator_.upload(b, std::vector<float>(b.floats(), value));
}

}  // namespace cnnsvo::depth
