#include "cnnsvo/gpu/buffer.hpp"

#include <algorithm>
#include <cstring>
#include <stdexcept>
#include <string>

namespace cnnsvo::gpu {

namespace {
constexpr VkBufferUsageFlags kUsage = VK_BUFFER_USAGE_STORAGE_BUFFER_BIT |
                                      VK_BUFFER_USAGE_UNIFORM_TEXEL_BUFFER_BIT |
                                      VK_BUFFER_USAGE_TRANSFER_SRC_BIT |
                                      VK_BUFFER_USAGE_TRANSFER_DST_BIT;
VkDeviceSize alignUp(VkDeviceSize v, VkDeviceSize a) { return (v + a - 1) / a * a; }

}  // namespace

// A standalone host-visible buffer for staging copies.
struct BufferAllocator::Staging {
  const Context& ctx;
  VkBuffer buffer = VK_NULL_HANDLE;
  VkDeviceMemory memory = VK_NULL_HANDLE;
  VkDeviceSize size = 0;
  void* mapped = nullptr;
  Staging(const Context& context, VkDeviceSize bytes) : ctx(context), size(bytes) {
    const VkDevice device = ctx.device();
    VkBufferCreateInfo bci{};
    bci.sType = VK_STRUCTURE_TYPE_BUFFER_CREATE_INFO;
    bci.size = bytes;
    bci.usage = VK_BUFFER_USAGE_TRANSFER_SRC_BIT | VK_BUFFER_USAGE_TRANSFER_DST_BIT;
    bci.sharingMode = VK_SHARING_MODE_EXCLUSIVE;
    check(vkCreateBuffer(device, &bci, nullptr, &buffer), "vkCreateBuffer (staging)");
    VkMemoryRequirements req{};
    vkGetBufferMemoryRequirements(device, buffer, &req);
    const auto type = ctx.findMemoryType(
        req.memoryTypeBits, VK_MEMORY_PROPERTY_HOST_VISIBLE_BIT | VK_MEMORY_PROPERTY_HOST_COHERENT_BIT,
        VK_MEMORY_PROPERTY_HOST_CACHED_BIT);
    if (!type) {
      vkDestroyBuffer(device, buffer, nullptr);
      throw VulkanError("staging buffer: the device has no host-visible coherent memory");
    }
    VkMemoryAllocateInfo mai{};
    mai.sType = VK_STRUCTURE_TYPE_MEMORY_ALLOCATE_INFO;
    mai.allocationSize = req.size;
    mai.memoryTypeIndex = *type;
    VkResult r = vkAllocateMemory(device, &mai, nullptr, &memory);
    if (r == VK_SUCCESS) r = vkBindBufferMemory(device, buffer, memory, 0);
    if (r == VK_SUCCESS) r = vkMapMemory(device, memory, 0, VK_WHOLE_SIZE, 0, &mapped);
    if (r != VK_SUCCESS) {
      release();
      check(r, "staging buffer allocation");
    }
  }
  void release() {
    if (buffer) vkDestroyBuffer(ctx.device(), buffer, nullptr);
    if (memory) vkFreeMemory(ctx.device(), memory, nullptr);
    buffer = VK_NULL_HANDLE;
    memory = VK_NULL_HANDLE;
  }
  ~Staging() {
    if (!ctx.hung()) release();  // a timed-out copy may still use it
  }
};

VkDeviceSize rangeAlignment(const VkPhysicalDeviceLimits& limits) {
  return std::max<VkDeviceSize>(
      {16, limits.minStorageBufferOffsetAlignment, limits.minTexelBufferOffsetAlignment});
}

BufferAllocator::BufferAllocator(const Context& context, const AllocatorOptions& options)
    : ctx_(context), options_(options) {
  alignment_ = rangeAlignment(context.limits());
  if (options_.block_size < alignment_) options_.block_size = alignment_;
}

BufferAllocator::~BufferAllocator() { reset(); }

void BufferAllocator::reset() {
  if (!ctx_.hung())  // else work that timed out may still use the blocks: they stay
    for (auto& b : blocks_) destroyBlock(b);
  blocks_.clear();
}

VkDeviceSize BufferAllocator::bytesAllocated() const {
  VkDeviceSize s = 0;
  for (const auto& b : blocks_) s += b.size;
  return s;
}

void BufferAllocator::destroyBlock(Block& b) {
  if (b.buffer) vkDestroyBuffer(ctx_.device(), b.buffer, nullptr);
  if (b.memory) vkFreeMemory(ctx_.device(), b.memory, nullptr);  // unmaps implicitly
  b = Block{};
}

namespace {
constexpr VkMemoryPropertyFlags kHostCoherent =
    VK_MEMORY_PROPERTY_HOST_VISIBLE_BIT | VK_MEMORY_PROPERTY_HOST_COHERENT_BIT;

// Integrated GPUs and CPU devices (lavapipe) have no memory of their own: mapping theirs costs
// nothing. On a discrete GPU a mapped device-local type is a window over the bus.
bool sharesTheHostsMemory(VkPhysicalDeviceType device) {
  return device == VK_PHYSICAL_DEVICE_TYPE_INTEGRATED_GPU || device == VK_PHYSICAL_DEVICE_TYPE_CPU;
}
}  // namespace

std::optional<std::uint32_t> deviceLocalMemoryType(const VkPhysicalDeviceMemoryProperties& memory,
                                                   std::uint32_t type_bits, VkPhysicalDeviceType device,
                                                   bool map) {
  const auto flags = [&](std::uint32_t i) { return memory.memoryTypes[i].propertyFlags; };
  const auto heapSize = [&](std::uint32_t i) { return memory.memoryHeaps[memory.memoryTypes[i].heapIndex].size; };
  std::vector<std::uint32_t> candidates;
  for (std::uint32_t i = 0; i < memory.memoryTypeCount; ++i)
    if ((type_bits & (1u << i)) && (flags(i) & VK_MEMORY_PROPERTY_DEVICE_LOCAL_BIT)) candidates.push_back(i);
  if (candidates.empty()) return std::nullopt;
  if (map && sharesTheHostsMemory(device))
    for (const std::uint32_t i : candidates)
      if ((flags(i) & kHostCoherent) == kHostCoherent) return i;
  std::uint32_t best = candidates.front();
  for (const std::uint32_t i : candidates) {
    const bool larger = heapSize(i) > heapSize(best);
    const bool hidden_in_as_large = heapSize(i) == heapSize(best) &&
                                    !(flags(i) & VK_MEMORY_PROPERTY_HOST_VISIBLE_BIT) &&
                                    (flags(best) & VK_MEMORY_PROPERTY_HOST_VISIBLE_BIT);
    if (larger || hidden_in_as_large) best = i;
  }
  return best;
}

namespace {
// The largest heap of the device: a block beyond it can never be allocated, and some drivers
// refuse even to create a buffer that large, with an error that gives no sizes.
VkDeviceSize largestHeap(const VkPhysicalDeviceMemoryProperties& memory) {
  VkDeviceSize most = 0;
  for (std::uint32_t i = 0; i < memory.memoryHeapCount; ++i) most = std::max(most, memory.memoryHeaps[i].size);
  return most;
}
}  // namespace

BufferAllocator::Block BufferAllocator::createBlock(VkDeviceSize size, MemoryKind kind) {
  const char* what = kind == MemoryKind::DeviceLocal ? "device-local" : "host-visible";
  if (size > largestHeap(ctx_.memoryProperties()))
    throw OutOfMemoryError("allocating a " + std::to_string(size >> 20) + " MiB " + what +
                               " block: the device's largest memory heap has " +
                               std::to_string(largestHeap(ctx_.memoryProperties()) >> 20) + " MiB",
                           VK_ERROR_OUT_OF_DEVICE_MEMORY);
  Block b;
  b.kind = kind;
  b.size = size;
  VkBufferCreateInfo bci{};
  bci.sType = VK_STRUCTURE_TYPE_BUFFER_CREATE_INFO;
  bci.size = size;
  bci.usage = kUsage;
  bci.sharingMode = VK_SHARING_MODE_EXCLUSIVE;
  check(vkCreateBuffer(ctx_.device(), &bci, nullptr, &b.buffer), "vkCreateBuffer");
  VkMemoryRequirements req{};
  vkGetBufferMemoryRequirements(ctx_.device(), b.buffer, &req);

  const auto& memory = ctx_.memoryProperties();
  const std::optional<std::uint32_t> type =
      kind == MemoryKind::DeviceLocal
          ? deviceLocalMemoryType(memory, req.memoryTypeBits, ctx_.deviceInfo().type, options_.map_device_local)
          : ctx_.findMemoryType(req.memoryTypeBits, kHostCoherent, VK_MEMORY_PROPERTY_HOST_CACHED_BIT);
  if (!type) {
    destroyBlock(b);
    throw VulkanError(std::string("no suitable memory type for a ") +
                      (kind == MemoryKind::DeviceLocal ? "device-local" : "host-visible") +
                      " buffer");
  }
  // A block beyond its heap can never be allocated, and asking the driver for one is at best
  // an error and at worst (some drivers, validation) undefined.
  const VkDeviceSize heap = memory.memoryHeaps[memory.memoryTypes[*type].heapIndex].size;
  if (req.size > heap) {
    destroyBlock(b);
    throw OutOfMemoryError("allocating a " + std::to_string(size >> 20) + " MiB " + what +
                               " block: its memory heap has " + std::to_string(heap >> 20) + " MiB",
                           VK_ERROR_OUT_OF_DEVICE_MEMORY);
  }
  VkMemoryAllocateInfo mai{};
  mai.sType = VK_STRUCTURE_TYPE_MEMORY_ALLOCATE_INFO;
  mai.allocationSize = req.size;
  mai.memoryTypeIndex = *type;
  VkResult r = vkAllocateMemory(ctx_.device(), &mai, nullptr, &b.memory);
  if (r == VK_SUCCESS) r = vkBindBufferMemory(ctx_.device(), b.buffer, b.memory, 0);
  const bool map = (memory.memoryTypes[*type].propertyFlags & kHostCoherent) == kHostCoherent &&
                   (kind == MemoryKind::HostVisible ||
                    (options_.map_device_local && sharesTheHostsMemory(ctx_.deviceInfo().type)));
  if (r == VK_SUCCESS && map) r = vkMapMemory(ctx_.device(), b.memory, 0, VK_WHOLE_SIZE, 0, &b.mapped);
  if (r != VK_SUCCESS) {
    destroyBlock(b);
    check(r, ("allocating a " + std::to_string(size >> 20) + " MiB block").c_str());
  }
  return b;
}

Buffer BufferAllocator::allocate(VkDeviceSize bytes, MemoryKind kind) {
  if (bytes == 0) throw std::invalid_argument("BufferAllocator::allocate: zero bytes");
  const VkDeviceSize size = alignUp(bytes, 16);
  Block* block = nullptr;
  for (auto& b : blocks_)
    if (b.kind == kind && alignUp(b.used, alignment_) + size <= b.size) {
      block = &b;
      break;
    }
  if (!block) {
    blocks_.push_back(createBlock(std::max(options_.block_size, alignUp(size, alignment_)), kind));
    block = &blocks_.back();
  }
  const VkDeviceSize offset = alignUp(block->used, alignment_);
  block->used = offset + size;
  Buffer out;
  out.buffer = block->buffer;
  out.offset = offset;
  out.size = size;
  out.kind = kind;
  out.mapped = block->mapped ? static_cast<char*>(block->mapped) + offset : nullptr;
  return out;
}

void BufferAllocator::upload(const Buffer& dst, const void* data, std::size_t bytes) const {
  if (bytes > dst.size)
    throw std::invalid_argument("BufferAllocator::upload: " + std::to_string(bytes) +
                                " bytes into a buffer of " + std::to_string(dst.size));
  if (dst.mapped) {
    std::memcpy(dst.mapped, data, bytes);  // coherent; visible to the next queue submission
    return;
  }
  copyViaStaging(dst, const_cast<void*>(data), bytes, true);
}

void BufferAllocator::download(const Buffer& src, void* data, std::size_t bytes) const {
  if (bytes > src.size)
    throw std::invalid_argument("BufferAllocator::download: " + std::to_string(bytes) +
                                " bytes from a buffer of " + std::to_string(src.size));
  if (src.mapped) {
    std::memcpy(data, src.mapped, bytes);  // CommandSequence ends with a shader->host barrier
    return;
  }
  copyViaStaging(src, data, bytes, false);
}

void BufferAllocator::copyViaStaging(const Buffer& device_buffer, void* host, std::size_t bytes,
                                     bool to_device) const {
  if (bytes == 0) return;
  const std::lock_guard<std::mutex> lock(staging_mutex_);
  if (!staging_ || staging_->size < bytes) {
    staging_.reset();
    staging_ = std::make_unique<Staging>(ctx_, bytes);
  }
  const Staging& staging = *staging_;
  if (to_device) std::memcpy(staging.mapped, host, bytes);
  try {
    submitCopy(device_buffer, staging, bytes, to_device);
  } catch (const TimeoutError&) {
    // The copy may still read or write it: the next copy must not share it, nor may it be
    // freed (Context::hung). It stays with the timed-out submission.
    (void)staging_.release();
    throw;
  }
  if (!to_device) std::memcpy(host, staging.mapped, bytes);
}

void BufferAllocator::submitCopy(const Buffer& device_buffer, const Staging& staging, std::size_t bytes,
                                 bool to_device) const {
  ctx_.submitAndWait([&](VkCommandBuffer cmd) {
    // Earlier compute work or an earlier copy on the buffer (write-after-read / read-after-write)
    // -> transfer. Two copies with no dispatch between them (an upload read back before any run)
    // need the transfer stage in the first scope: a fence wait makes writes available, not
    // visible to the next submission's transfer.
    VkMemoryBarrier before{};
    before.sType = VK_STRUCTURE_TYPE_MEMORY_BARRIER;
    before.srcAccessMask = VK_ACCESS_SHADER_WRITE_BIT | VK_ACCESS_SHADER_READ_BIT | VK_ACCESS_TRANSFER_WRITE_BIT;
    before.dstAccessMask = to_device ? VK_ACCESS_TRANSFER_WRITE_BIT : VK_ACCESS_TRANSFER_READ_BIT;
    vkCmdPipelineBarrier(cmd, VK_PIPELINE_STAGE_COMPUTE_SHADER_BIT | VK_PIPELINE_STAGE_TRANSFER_BIT,
                         VK_PIPELINE_STAGE_TRANSFER_BIT, 0, 1, &before, 0, nullptr, 0, nullptr);
    VkBufferCopy region{};
    region.size = bytes;
    if (to_device) {
      region.dstOffset = device_buffer.offset;
      vkCmdCopyBuffer(cmd, staging.buffer, device_buffer.buffer, 1, &region);
    } else {
      region.srcOffset = device_buffer.offset;
      vkCmdCopyBuffer(cmd, device_buffer.buffer, staging.buffer, 1, &region);
    }
    // Transfer -> later compute (uploads) or -> host (downloads).
    VkMemoryBarrier after{};
    after.sType = VK_STRUCTURE_TYPE_MEMORY_BARRIER;
    after.srcAccessMask = VK_ACCESS_TRANSFER_WRITE_BIT;
    after.dstAccessMask = to_device ? (VK_ACCESS_SHADER_READ_BIT | VK_ACCESS_SHADER_WRITE_BIT)
                                    : VK_ACCESS_HOST_READ_BIT;
    vkCmdPipelineBarrier(cmd, VK_PIPELINE_STAGE_TRANSFER_BIT,
                         to_device ? VK_PIPELINE_STAGE_COMPUTE_SHADER_BIT : VK_PIPELINE_STAGE_HOST_BIT,
                         0, 1, &after, 0, nullptr, 0, nullptr);
  });
}

}  // namespace cnnsvo::gpu
