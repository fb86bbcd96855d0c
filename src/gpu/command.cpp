#include "cnnsvo/gpu/command.hpp"

#include <algorithm>
#include <array>
#include <stdexcept>

namespace cnnsvo::gpu {

namespace {
constexpr std::uint32_t kSetsPerPool = 128;
constexpr std::uint32_t kMaxBindingsPerSet = 8;

VkFormat viewFormat(TexelFormat t) {
  return t == TexelFormat::Rgba32Float ? VK_FORMAT_R32G32B32A32_SFLOAT : VK_FORMAT_R32_SFLOAT;
}
VkDeviceSize texelBytes(TexelFormat t) { return t == TexelFormat::Rgba32Float ? 16 : 4; }
}  // namespace

CommandSequence::CommandSequence(const Context& context, std::uint32_t max_dispatches)
    : ctx_(context), max_dispatches_(max_dispatches) {
  const VkDevice dev = ctx_.device();
  VkCommandBufferAllocateInfo ai{};
  ai.sType = VK_STRUCTURE_TYPE_COMMAND_BUFFER_ALLOCATE_INFO;
  ai.commandPool = ctx_.commandPool();
  ai.level = VK_COMMAND_BUFFER_LEVEL_PRIMARY;
  ai.commandBufferCount = 1;
  check(vkAllocateCommandBuffers(dev, &ai, &cmd_), "vkAllocateCommandBuffers");
  try {
    VkFenceCreateInfo fci{};
    fci.sType = VK_STRUCTURE_TYPE_FENCE_CREATE_INFO;
    check(vkCreateFence(dev, &fci, nullptr, &fence_), "vkCreateFence");
    if (ctx_.timestampsSupported() && max_dispatches_ > 0) {
      VkQueryPoolCreateInfo qci{};
      qci.sType = VK_STRUCTURE_TYPE_QUERY_POOL_CREATE_INFO;
      qci.queryType = VK_QUERY_TYPE_TIMESTAMP;
      qci.queryCount = 2 * max_dispatches_;
      check(vkCreateQueryPool(dev, &qci, nullptr, &query_pool_), "vkCreateQueryPool");
    }
  } catch (...) {
    if (fence_) vkDestroyFence(dev, fence_, nullptr);
    vkFreeCommandBuffers(dev, ctx_.commandPool(), 1, &cmd_);
    throw;
  }
}

CommandSequence::~CommandSequence() {
  const VkDevice dev = ctx_.device();
  // A submission that timed out may still run: what it uses stays (Context::hung).
  if (ctx_.hung()) return;
  if (in_flight_) vkWaitForFences(dev, 1, &fence_, VK_TRUE, ctx_.fenceTimeoutNs());
  for (auto p : pools_) vkDestroyDescriptorPool(dev, p, nullptr);
  for (auto v : views_) vkDestroyBufferView(dev, v, nullptr);
  if (query_pool_) vkDestroyQueryPool(dev, query_pool_, nullptr);
  vkDestroyFence(dev, fence_, nullptr);
  vkFreeCommandBuffers(dev, ctx_.commandPool(), 1, &cmd_);
}

VkDescriptorSet CommandSequence::allocateSet(VkDescriptorSetLayout layout, std::uint32_t bindings) {
  if (bindings > kMaxBindingsPerSet)
    throw std::invalid_argument("CommandSequence: more than 8 buffer bindings in one dispatch");
  if (pools_.empty() || sets_in_last_pool_ == kSetsPerPool) {
    const std::array<VkDescriptorPoolSize, 2> sizes{
        VkDescriptorPoolSize{VK_DESCRIPTOR_TYPE_STORAGE_BUFFER, kSetsPerPool * kMaxBindingsPerSet},
        VkDescriptorPoolSize{VK_DESCRIPTOR_TYPE_UNIFORM_TEXEL_BUFFER,
                             kSetsPerPool * kMaxBindingsPerSet}};
    VkDescriptorPoolCreateInfo pci{};
    pci.sType = VK_STRUCTURE_TYPE_DESCRIPTOR_POOL_CREATE_INFO;
    pci.maxSets = kSetsPerPool;
    pci.poolSizeCount = static_cast<std::uint32_t>(sizes.size());
    pci.pPoolSizes = sizes.data();
    VkDescriptorPool pool = VK_NULL_HANDLE;
    check(vkCreateDescriptorPool(ctx_.device(), &pci, nullptr, &pool), "vkCreateDescriptorPool");
    pools_.push_back(pool);
    sets_in_last_pool_ = 0;
  }
  VkDescriptorSetAllocateInfo ai{};
  ai.sType = VK_STRUCTURE_TYPE_DESCRIPTOR_SET_ALLOCATE_INFO;
  ai.descriptorPool = pools_.back();
  ai.descriptorSetCount = 1;
  ai.pSetLayouts = &layout;
  VkDescriptorSet set = VK_NULL_HANDLE;
  check(vkAllocateDescriptorSets(ctx_.device(), &ai, &set), "vkAllocateDescriptorSets");
  ++sets_in_last_pool_;
  return set;
}

void CommandSequence::checkTexelBinding(const Binding& binding, const std::string& name) const {
  const VkDeviceSize texel_bytes = texelBytes(binding.texel);
  if (binding.access != Access::Read)
    throw std::invalid_argument(name + ": a texel-buffer binding is read-only");
  if (binding.buffer.size % texel_bytes != 0 ||
      binding.buffer.size / texel_bytes > ctx_.limits().maxTexelBufferElements)
    throw std::invalid_argument(name + ": a texel buffer of " + std::to_string(binding.buffer.size) +
                                " bytes (the device takes at most " +
                                std::to_string(ctx_.limits().maxTexelBufferElements) + " texels of " +
                                std::to_string(texel_bytes) + " bytes)");
}

VkBufferView CommandSequence::createView(const Binding& binding) {
  VkBufferViewCreateInfo vci{};
  vci.sType = VK_STRUCTURE_TYPE_BUFFER_VIEW_CREATE_INFO;
  vci.buffer = binding.buffer.buffer;
  vci.format = viewFormat(binding.texel);
  vci.offset = binding.buffer.offset;
  vci.range = binding.buffer.size;
  VkBufferView view = VK_NULL_HANDLE;
  check(vkCreateBufferView(ctx_.device(), &vci, nullptr, &view), "vkCreateBufferView");
  views_.push_back(view);
  return view;
}

void CommandSequence::begin() {
  const VkDevice dev = ctx_.device();
  if (in_flight_) {  // only after a submit() that timed out
    ctx_.waitFence(fence_, "CommandSequence::begin");
    in_flight_ = false;
  }
  // Descriptor sets of the previous recording are no longer referenced: drop their pools.
  for (auto p : pools_) vkDestroyDescriptorPool(dev, p, nullptr);
  pools_.clear();
  for (auto v : views_) vkDestroyBufferView(dev, v, nullptr);
  views_.clear();
  sets_in_last_pool_ = 0;
  pending_writes_.clear();
  pending_reads_.clear();
  names_.clear();
  timings_.clear();
  barriers_ = 0;
  buffer_barriers_ = 0;
  split_dispatches_ = 0;
  check(vkResetCommandBuffer(cmd_, 0), "vkResetCommandBuffer");
  VkCommandBufferBeginInfo bi{};
  bi.sType = VK_STRUCTURE_TYPE_COMMAND_BUFFER_BEGIN_INFO;
  check(vkBeginCommandBuffer(cmd_, &bi), "vkBeginCommandBuffer");
  if (query_pool_) vkCmdResetQueryPool(cmd_, query_pool_, 0, 2 * max_dispatches_);
  recording_ = true;
  recorded_ = false;
}

void CommandSequence::dispatch(const ComputePipeline& pipeline, std::span<const Binding> bindings,
                               const void* push, std::uint32_t push_bytes, std::uint32_t groups_x,
                               std::uint32_t groups_y, std::uint32_t groups_z, std::string name) {
  if (!recording_) throw std::logic_error("CommandSequence::dispatch outside begin()/end()");
  const auto& desc = pipeline.desc();
  if (bindings.size() != desc.buffer_bindings)
    throw std::invalid_argument(name + ": " + std::to_string(bindings.size()) + " buffers for " +
                                desc.shader + ", which has " +
                                std::to_string(desc.buffer_bindings) + " bindings");
  if (push_bytes != desc.push_constant_bytes)
    throw std::invalid_argument(name + ": " + std::to_string(push_bytes) +
                                " push-constant bytes for " + desc.shader + ", which takes " +
                                std::to_string(desc.push_constant_bytes));
  if (query_pool_ && names_.size() >= max_dispatches_)
    throw std::length_error("CommandSequence: more than " + std::to_string(max_dispatches_) +
                            " dispatches (raise max_dispatches)");
  const auto& lim = ctx_.limits().maxComputeWorkGroupCount;
  const bool over_limits = groups_x > lim[0] || groups_y > lim[1] || groups_z > lim[2];
  if (groups_x == 0 || groups_y == 0 || groups_z == 0 || (over_limits && !ctx_.dispatchBaseSupported()))
    throw std::invalid_argument(name + ": workgroup count " + std::to_string(groups_x) + "x" +
                                std::to_string(groups_y) + "x" + std::to_string(groups_z) +
                                " outside the device's limits " + std::to_string(lim[0]) + "x" +
                                std::to_string(lim[1]) + "x" + std::to_string(lim[2]) +
                                (groups_x && groups_y && groups_z ? " (a Vulkan 1.0 device cannot split it)" : ""));

  // Hazards against the dispatches since the last barrier.
  bool need_memory = false, need_execution = false;
  std::vector<Range> reads, writes;
  for (std::size_t i = 0; i < bindings.size(); ++i) {
    const auto& b = bindings[i];
    if (!b.buffer) throw std::invalid_argument(name + ": unset buffer binding");
    if (((desc.texel_bindings >> i) & 1u) != (b.texel != TexelFormat::None ? 1u : 0u))
      throw std::invalid_argument(name + ": binding " + std::to_string(i) + " of " + desc.shader +
                                  (b.texel == TexelFormat::None ? " is a texel buffer"
                                                                : " is a storage buffer"));
    if (b.texel != TexelFormat::None) checkTexelBinding(b, name);
    if (b.texel == TexelFormat::None && b.buffer.size > ctx_.limits().maxStorageBufferRange)
      throw std::invalid_argument(name + ": a storage buffer of " + std::to_string(b.buffer.size) +
                                  " bytes at binding " + std::to_string(i) +
                                  " (the device takes at most " +
                                  std::to_string(ctx_.limits().maxStorageBufferRange) + ")");
    const Range r{b.buffer.buffer, b.buffer.offset, b.buffer.size};
    const bool rd = b.access != Access::Write, wr = b.access != Access::Read;
    for (const auto& w : pending_writes_) need_memory = need_memory || w.overlaps(r);
    if (wr)
      for (const auto& p : pending_reads_) need_execution = need_execution || p.overlaps(r);
    if (rd) reads.push_back(r);
    if (wr) writes.push_back(r);
  }
  if (need_memory || need_execution) {
    // Every pending write is made visible, whatever hazard called the barrier: the pending
    // lists are cleared below, so a write left out here would reach a later reader unseen.
    std::vector<VkBufferMemoryBarrier> mb;
    for (const auto& w : pending_writes_) {
      VkBufferMemoryBarrier m{};
      m.sType = VK_STRUCTURE_TYPE_BUFFER_MEMORY_BARRIER;
      m.srcAccessMask = VK_ACCESS_SHADER_WRITE_BIT;
      m.dstAccessMask = VK_ACCESS_SHADER_READ_BIT | VK_ACCESS_SHADER_WRITE_BIT;
      m.srcQueueFamilyIndex = VK_QUEUE_FAMILY_IGNORED;
      m.dstQueueFamilyIndex = VK_QUEUE_FAMILY_IGNORED;
      m.buffer = w.buffer;
      m.offset = w.offset;
      m.size = w.size;
      mb.push_back(m);
    }
    vkCmdPipelineBarrier(cmd_, VK_PIPELINE_STAGE_COMPUTE_SHADER_BIT,
                         VK_PIPELINE_STAGE_COMPUTE_SHADER_BIT, 0, 0, nullptr,
                         static_cast<std::uint32_t>(mb.size()), mb.data(), 0, nullptr);
    ++barriers_;
    buffer_barriers_ += mb.size();
    pending_writes_.clear();
    pending_reads_.clear();
  }
  pending_reads_.insert(pending_reads_.end(), reads.begin(), reads.end());
  pending_writes_.insert(pending_writes_.end(), writes.begin(), writes.end());

  const VkDescriptorSet set = allocateSet(pipeline.setLayout(), desc.buffer_bindings);
  std::vector<VkDescriptorBufferInfo> infos(bindings.size());
  std::vector<VkBufferView> views(bindings.size(), VK_NULL_HANDLE);
  std::vector<VkWriteDescriptorSet> w(bindings.size());
  for (std::size_t i = 0; i < bindings.size(); ++i) {
    w[i] = VkWriteDescriptorSet{};
    w[i].sType = VK_STRUCTURE_TYPE_WRITE_DESCRIPTOR_SET;
    w[i].dstSet = set;
    w[i].dstBinding = static_cast<std::uint32_t>(i);
    w[i].descriptorCount = 1;
    if ((desc.texel_bindings >> i) & 1u) {
      views[i] = createView(bindings[i]);
      w[i].descriptorType = VK_DESCRIPTOR_TYPE_UNIFORM_TEXEL_BUFFER;
      w[i].pTexelBufferView = &views[i];
    } else {
      infos[i] = {bindings[i].buffer.buffer, bindings[i].buffer.offset, bindings[i].buffer.size};
      w[i].descriptorType = VK_DESCRIPTOR_TYPE_STORAGE_BUFFER;
      w[i].pBufferInfo = &infos[i];
    }
  }
  vkUpdateDescriptorSets(ctx_.device(), static_cast<std::uint32_t>(w.size()), w.data(), 0, nullptr);

  const auto q = static_cast<std::uint32_t>(2 * names_.size());
  if (query_pool_) vkCmdWriteTimestamp(cmd_, VK_PIPELINE_STAGE_BOTTOM_OF_PIPE_BIT, query_pool_, q);
  vkCmdBindPipeline(cmd_, VK_PIPELINE_BIND_POINT_COMPUTE, pipeline.pipeline());
  vkCmdBindDescriptorSets(cmd_, VK_PIPELINE_BIND_POINT_COMPUTE, pipeline.layout(), 0, 1, &set, 0,
                          nullptr);
  if (push_bytes)
    vkCmdPushConstants(cmd_, pipeline.layout(), VK_SHADER_STAGE_COMPUTE_BIT, 0, push_bytes, push);
  recordGrid(groups_x, groups_y, groups_z);
  if (query_pool_)
    vkCmdWriteTimestamp(cmd_, VK_PIPELINE_STAGE_BOTTOM_OF_PIPE_BIT, query_pool_, q + 1);
  names_.push_back(std::move(name));
}

// The grid as chunks of at most the device's workgroup counts, each with its base: the shaders
// see the whole grid's gl_WorkGroupID and gl_GlobalInvocationID (none reads gl_NumWorkGroups).
// The chunks of one dispatch write what the whole grid writes, so no barrier goes between them.
void CommandSequence::recordGrid(std::uint32_t groups_x, std::uint32_t groups_y,
                                 std::uint32_t groups_z) {
  const auto& lim = ctx_.limits().maxComputeWorkGroupCount;
  if (groups_x <= lim[0] && groups_y <= lim[1] && groups_z <= lim[2]) {
    vkCmdDispatch(cmd_, groups_x, groups_y, groups_z);
    return;
  }
  // 64-bit steps: a limit near 2^31 would wrap a 32-bit base.
  const auto chunk = [](std::uint64_t base, std::uint32_t total, std::uint32_t limit) {
    return static_cast<std::uint32_t>(std::min<std::uint64_t>(limit, total - base));
  };
  for (std::uint64_t z = 0; z < groups_z; z += lim[2])
    for (std::uint64_t y = 0; y < groups_y; y += lim[1])
      for (std::uint64_t x = 0; x < groups_x; x += lim[0]) {
        vkCmdDispatchBase(cmd_, static_cast<std::uint32_t>(x), static_cast<std::uint32_t>(y),
                          static_cast<std::uint32_t>(z), chunk(x, groups_x, lim[0]),
                          chunk(y, groups_y, lim[1]), chunk(z, groups_z, lim[2]));
        ++split_dispatches_;
      }
}

void CommandSequence::end() {
  if (!recording_) throw std::logic_error("CommandSequence::end without begin()");
  // Every shader write visible to the host (downloads of mapped memory after the fence).
  VkMemoryBarrier mb{};
  mb.sType = VK_STRUCTURE_TYPE_MEMORY_BARRIER;
  mb.srcAccessMask = VK_ACCESS_SHADER_WRITE_BIT;
  mb.dstAccessMask = VK_ACCESS_HOST_READ_BIT;
  vkCmdPipelineBarrier(cmd_, VK_PIPELINE_STAGE_COMPUTE_SHADER_BIT, VK_PIPELINE_STAGE_HOST_BIT, 0,
                       1, &mb, 0, nullptr, 0, nullptr);
  check(vkEndCommandBuffer(cmd_), "vkEndCommandBuffer");
  recording_ = false;
  recorded_ = true;
}

void CommandSequence::submit() {
  if (!recorded_) throw std::logic_error("CommandSequence::submit before end()");
  ctx_.refuseIfHung("CommandSequence::submit");
  const VkDevice dev = ctx_.device();
  if (in_flight_) {
    ctx_.waitFence(fence_, "CommandSequence::submit (previous run)");
    in_flight_ = false;
  }
  check(vkResetFences(dev, 1, &fence_), "vkResetFences");
  VkSubmitInfo si{};
  si.sType = VK_STRUCTURE_TYPE_SUBMIT_INFO;
  si.commandBufferCount = 1;
  si.pCommandBuffers = &cmd_;
  check(vkQueueSubmit(ctx_.queue(), 1, &si, fence_), "vkQueueSubmit");
  in_flight_ = true;
  ctx_.waitFence(fence_, "CommandSequence::submit");
  in_flight_ = false;

  timings_.clear();
  if (query_pool_ && !names_.empty()) {
    const auto n = static_cast<std::uint32_t>(2 * names_.size());
    std::vector<std::uint64_t> ts(n);
    check(vkGetQueryPoolResults(dev, query_pool_, 0, n, n * sizeof(std::uint64_t), ts.data(),
                                sizeof(std::uint64_t), VK_QUERY_RESULT_64_BIT | VK_QUERY_RESULT_WAIT_BIT),
          "vkGetQueryPoolResults");
    const std::uint32_t bits = ctx_.timestampValidBits();
    const std::uint64_t mask = bits >= 64 ? ~0ull : ((1ull << bits) - 1);
    for (std::size_t i = 0; i < names_.size(); ++i) {
      const std::uint64_t ticks = (ts[2 * i + 1] - ts[2 * i]) & mask;
      timings_.push_back({names_[i], static_cast<double>(ticks) * ctx_.timestampPeriodNs() * 1e-6});
    }
  }
}

double CommandSequence::totalMs() const {
  double s = 0;
  for (const auto& t : timings_) s += t.ms;
  return s;
}

}  // namespace cnnsvo::gpu
