#pragma once
// Compute pipelines: one shader, N buffer bindings (set 0, bindings 0..N-1: storage buffers, or
// uniform texel buffers where texel_bindings has bit i set), a push constant block, and
// specialization constants with ids 0..M-1 (32-bit values).
#include <vulkan/vulkan.h>

#include <cstdint>
#include <map>
#include <memory>
#include <string>
#include <vector>

#include "cnnsvo/gpu/context.hpp"

namespace cnnsvo::gpu {

struct PipelineDesc {
  std::string shader;                       // embedded shader name
  std::uint32_t buffer_bindings = 0;        // buffers at bindings 0..N-1
  std::uint32_t push_constant_bytes = 0;    // multiple of 4, <= maxPushConstantsSize
  std::vector<std::uint32_t> spec_constants;  // value of constant_id i (int bits)
  std::uint32_t texel_bindings = 0;         // bit i: binding i is a uniform texel buffer
  std::string key() const;
};

class ComputePipeline {
 public:
  ComputePipeline(const Context& context, PipelineDesc desc);
  ~ComputePipeline();
  ComputePipeline(const ComputePipeline&) = delete;
  ComputePipeline& operator=(const ComputePipeline&) = delete;

  VkPipeline pipeline() const { return pipeline_; }
  VkPipelineLayout layout() const { return layout_; }
  VkDescriptorSetLayout setLayout() const { return set_layout_; }
  const PipelineDesc& desc() const { return desc_; }

 private:
  const Context& ctx_;
  PipelineDesc desc_;
  VkDescriptorSetLayout set_layout_ = VK_NULL_HANDLE;
  VkPipelineLayout layout_ = VK_NULL_HANDLE;
  VkPipeline pipeline_ = VK_NULL_HANDLE;
};

// Pipelines built once per distinct description.
class PipelineCache {
 public:
  explicit PipelineCache(const Context& context) : ctx_(context) {}
  const ComputePipeline& get(const PipelineDesc& desc);
  std::size_t size() const { return pipelines_.size(); }

 private:
  const Context& ctx_;
  std::map<std::string, std::unique_ptr<ComputePipeline>> pipelines_;
};

}  // namespace cnnsvo::gpu
