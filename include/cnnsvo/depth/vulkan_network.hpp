#pragma once
// The "vulkan" backend: the monodepth network as hand-written compute shaders (gpu module).
//
// Built once: the weights are uploaded in the shaders' blocked layout, every storage tensor
// (network_plan.hpp: a concat and the tensors inside it share one buffer) is allocated, and the
// WHOLE network is recorded into ONE CommandSequence, a timestamp pair per dispatch named by
// the TF scope of a convolution ("model/encoder/Conv_3") or the label of another op ("pool1").
// Each run only uploads the input, re-submits that recording and downloads disp1 channel 0.
// Vulkan + standard library only (network core): cnnsvo-bench-depth links nothing else.
#include <cstdint>
#include <optional>
#include <string>
#include <vector>

#include "cnnsvo/depth/disparity_network.hpp"
#include "cnnsvo/depth/monodepth_graph.hpp"
#include "cnnsvo/depth/network_plan.hpp"
#include "cnnsvo/depth/network_weights.hpp"
#include "cnnsvo/gpu/buffer.hpp"
#include "cnnsvo/gpu/command.hpp"
#include "cnnsvo/gpu/context.hpp"
#include "cnnsvo/gpu/ops.hpp"

namespace cnnsvo::depth {

class VulkanDisparityNetwork : public DisparityNetwork {
 public:
  // Validates `weights` against `graph` (InputError naming `source` and the tensor) before
  // touching the device. `context` must outlive this object. `conv3x3`: how the 3x3 stride-1
  // convolutions with 32 or more output channels (half of the network's work) are computed
  // where their transformed tensors fit the device's buffer limits; the others are always
  // Direct (Winograd does not pay with fewer channels). `memory`: the allocator's options
  // (map_device_local = false gives lavapipe a discrete GPU's path: staged weights, staged
  // per-frame input and readback).
  VulkanDisparityNetwork(const gpu::Context& context, NetworkGraph graph,
                         const NetworkWeights& weights, const std::string& source = "weights",
                         gpu::ConvAlgorithm conv3x3 = gpu::ConvAlgorithm::Winograd,
                         const gpu::AllocatorOptions& memory = {});

  std::string describe() const override;
  int inputWidth() const override;
  int inputHeight() const override;
  // Upload, one submission of the recorded network, download of disp1 channel 0.
  std::vector<float> disparity(const std::vector<float>& rgb) override;
  // Uploads the 8-bit image as it is and runs input_prep.comp as the first dispatch of the
  // recording (re-recorded only when the image's size, layout or the filter change).
  std::vector<float> disparityFromImage(const kernels::ImageU8View& image,
                                        kernels::ResizeFilter filter) override;

  // Per executed op of the last run (ms from timestamps, the sum of the op's dispatches: a
  // Winograd convolution has three; empty when the queue has none), in recording order, with
  // each op's flops (a direct convolution's count, whatever the algorithm).
  std::vector<LayerTiming> timings() const;
  std::size_t dispatchCount() const { return sequence_.dispatchCount(); }

  // For tests: a tensor of the last run (its channel slice, C x H x W), and filling every
  // activation and scratch buffer with `value` (NaN poisoning: an element no shader writes
  // stays NaN).
  std::vector<float> downloadTensor(int id) const;
  void fillActivations(float value);

  const NetworkGraph& graph() const { return graph_; }
  const gpu::Context& context() const { return ctx_; }
  std::uint64_t deviceBytes() const { return allocator_.bytesAllocated(); }

 private:
  void uploadWeights(const NetworkWeights& weights);
  void allocateTensors();
  // The source image layout a recording prepares its input from; none: the input tensor is
  // uploaded as floats.
  struct ImageLayout {
    int width = 0, height = 0;
    std::size_t stride = 0;
    kernels::PixelOrder order = kernels::PixelOrder::Grey;
    kernels::ResizeFilter filter = kernels::ResizeFilter::Bilinear;
    bool operator==(const ImageLayout&) const = default;
  };
  void record(const std::optional<ImageLayout>& image);
  std::vector<float> downloadDisparity() const;
  void recordOp(const Op& op, std::size_t index);
  gpu::TensorSlice slice(int id) const;
  gpu::Buffer channelRange(int id, int channel, int channels) const;

  const gpu::Context& ctx_;
  NetworkGraph graph_;
  std::vector<TensorPlacement> placement_;
  gpu::BufferAllocator allocator_;
  gpu::Operations ops_;
  gpu::CommandSequence sequence_;
  std::vector<gpu::ConvLayer> layers_;  // indexed by op; default for non-convs
  std::vector<gpu::Buffer> storage_;    // indexed by tensor id; unset unless a storage
  gpu::ConvAlgorithm conv3x3_;
  gpu::WinogradScratch winograd_scratch_;  // shared by every Winograd layer
  std::vector<double> flops_;           // per recorded op (a Winograd layer: one, for 3 dispatches)
  gpu::Buffer image_bytes_;             // host-visible upload of the 8-bit camera image
  std::optional<ImageLayout> recorded_image_;  // what the current recording prepares from
  bool recording_complete_ = false;            // false: no usable recording (record() threw)
};

}  // namespace cnnsvo::depth
