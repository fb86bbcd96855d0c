#include "cnnsvo/gpu/pipeline.hpp"

#include <stdexcept>

#include "cnnsvo/gpu/shaders.hpp"

namespace cnnsvo::gpu {

std::string PipelineDesc::key() const {
  std::string k = shader + "/b" + std::to_string(buffer_bindings) + "/p" +
                  std::to_string(push_constant_bytes);
  for (auto v : spec_constants) k += "/" + std::to_string(v);
  return k + "/t" + std::to_string(texel_bindings);
}

ComputePipeline::ComputePipeline(const Context& context, PipelineDesc desc)
    : ctx_(context), desc_(std::move(desc)) {
  if (desc_.push_constant_bytes % 4 != 0 ||
      desc_.push_constant_bytes > context.limits().maxPushConstantsSize)
    throw std::invalid_argument("pipeline " + desc_.shader + ": push constant block of " +
                                std::to_string(desc_.push_constant_bytes) + " bytes");
  const auto spirv = shaderSpirv(desc_.shader);
  const VkDevice dev = context.device();
  VkShaderModule module = VK_NULL_HANDLE;
  try {
    std::vector<VkDescriptorSetLayoutBinding> bindings(desc_.buffer_bindings);
    for (std::uint32_t i = 0; i < desc_.buffer_bindings; ++i) {
      bindings[i].binding = i;
      bindings[i].descriptorType = (desc_.texel_bindings >> i) & 1u
                                       ? VK_DESCRIPTOR_TYPE_UNIFORM_TEXEL_BUFFER
                                       : VK_DESCRIPTOR_TYPE_STORAGE_BUFFER;
      bindings[i].descriptorCount = 1;
      bindings[i].stageFlags = VK_SHADER_STAGE_COMPUTE_BIT;
    }
    VkDescriptorSetLayoutCreateInfo dci{};
    dci.sType = VK_STRUCTURE_TYPE_DESCRIPTOR_SET_LAYOUT_CREATE_INFO;
    dci.bindingCount = desc_.buffer_bindings;
    dci.pBindings = bindings.data();
    check(vkCreateDescriptorSetLayout(dev, &dci, nullptr, &set_layout_), "vkCreateDescriptorSetLayout");

    VkPushConstantRange range{VK_SHADER_STAGE_COMPUTE_BIT, 0, desc_.push_constant_bytes};
    VkPipelineLayoutCreateInfo lci{};
    lci.sType = VK_STRUCTURE_TYPE_PIPELINE_LAYOUT_CREATE_INFO;
    lci.setLayoutCount = 1;
    lci.pSetLayouts = &set_layout_;
    lci.pushConstantRangeCount = desc_.push_constant_bytes ? 1 : 0;
    lci.pPushConstantRanges = &range;
    check(vkCreatePipelineLayout(dev, &lci, nullptr, &layout_), "vkCreatePipelineLayout");

    VkShaderModuleCreateInfo mci{};
    mci.sType = VK_STRUCTURE_TYPE_SHADER_MODULE_CREATE_INFO;
    mci.codeSize = spirv.size() * sizeof(std::uint32_t);
    mci.pCode = spirv.data();
    check(vkCreateShaderModule(dev, &mci, nullptr, &module), "vkCreateShaderModule");

    std::vector<VkSpecializationMapEntry> entries(desc_.spec_constants.size());
    for (std::uint32_t i = 0; i < entries.size(); ++i)
      entries[i] = {i, static_cast<std::uint32_t>(i * sizeof(std::uint32_t)), sizeof(std::uint32_t)};
    VkSpecializationInfo spec{};
    spec.mapEntryCount = static_cast<std::uint32_t>(entries.size());
    spec.pMapEntries = entries.data();
    spec.dataSize = desc_.spec_constants.size() * sizeof(std::uint32_t);
    spec.pData = desc_.spec_constants.data();

    VkComputePipelineCreateInfo pci{};
    pci.sType = VK_STRUCTURE_TYPE_COMPUTE_PIPELINE_CREATE_INFO;
    pci.stage.sType = VK_STRUCTURE_TYPE_PIPELINE_SHADER_STAGE_CREATE_INFO;
    pci.stage.stage = VK_SHADER_STAGE_COMPUTE_BIT;
    pci.stage.module = module;
    pci.stage.pName = "main";
    pci.stage.pSpecializationInfo = entries.empty() ? nullptr : &spec;
    pci.layout = layout_;
    // CommandSequence splits a grid beyond the device's workgroup counts (vkCmdDispatchBase).
    if (context.dispatchBaseSupported()) pci.flags |= VK_PIPELINE_CREATE_DISPATCH_BASE_BIT;
    check(vkCreateComputePipelines(dev, VK_NULL_HANDLE, 1, &pci, nullptr, &pipeline_),
          ("vkCreateComputePipelines (" + desc_.shader + ")").c_str());
  } catch (...) {
    if (module) vkDestroyShaderModule(dev, module, nullptr);
    if (layout_) vkDestroyPipelineLayout(dev, layout_, nullptr);
    if (set_layout_) vkDestroyDescriptorSetLayout(dev, set_layout_, nullptr);
    throw;
  }
  vkDestroyShaderModule(dev, module, nullptr);
}

ComputePipeline::~ComputePipeline() {
  if (ctx_.hung()) return;  // a timed-out submission may still run it
  const VkDevice dev = ctx_.device();
  vkDestroyPipeline(dev, pipeline_, nullptr);
  vkDestroyPipelineLayout(dev, layout_, nullptr);
  vkDestroyDescriptorSetLayout(dev, set_layout_, nullptr);
}

const ComputePipeline& PipelineCache::get(const PipelineDesc& desc) {
  auto key = desc.key();
  auto it = pipelines_.find(key);
  if (it == pipelines_.end())
    it = pipelines_.emplace(std::move(key), std::make_unique<ComputePipeline>(ctx_, desc)).first;
  return *it->second;
}

}  // namespace cnnsvo::gpu
