#pragma once
// Storage buffers sub-allocated from a few large VkDeviceMemory blocks.
//
// Each block is one VkDeviceMemory bound to one VkBuffer covering it; a gpu::Buffer is a range
// (VkBuffer, offset, size) of a block, aligned to minStorageBufferOffsetAlignment and
// minTexelBufferOffsetAlignment so it can be bound as a storage-buffer descriptor, or viewed as
// a texel buffer, on its own. Allocation is a bump pointer per block; memory is returned all at
// once (reset() or the allocator's destruction), which fits a network whose tensors are all
// allocated when it is built.
#include <vulkan/vulkan.h>

#include <cstddef>
#include <cstdint>
#include <memory>
#include <mutex>
#include <optional>
#include <vector>

#include "cnnsvo/gpu/context.hpp"

namespace cnnsvo::gpu {

enum class MemoryKind {
  DeviceLocal,  // where the shaders run fastest; on a discrete GPU not host-visible (staging)
  HostVisible,  // host-visible and coherent (mapped): readback, per-frame inputs
};

struct Buffer {
  VkBuffer buffer = VK_NULL_HANDLE;
  VkDeviceSize offset = 0;  // bytes into `buffer`
  VkDeviceSize size = 0;    // bytes
  void* mapped = nullptr;   // host pointer to the range, or nullptr (then upload via staging)
  MemoryKind kind = MemoryKind::DeviceLocal;

  explicit operator bool() const { return buffer != VK_NULL_HANDLE; }
  std::size_t floats() const { return static_cast<std::size_t>(size / sizeof(float)); }
};

struct AllocatorOptions {
  VkDeviceSize block_size = 64ull << 20;  // larger requests get a dedicated block
  // Map device-local memory where the device's memory is the host's (lavapipe, integrated
  // GPUs) so uploads are a memcpy. false forces the staging path (tests it on lavapipe). A
  // discrete GPU always takes the staging path (see deviceLocalMemoryType).
  bool map_device_local = true;
};

// The memory type of device-local blocks among `type_bits` (nullopt: none is device-local).
// Where the device's memory is the host's (integrated GPU, CPU) and `map` asks for it, a
// host-visible coherent one. Otherwise the type in the largest device-local heap, and of those
// one the host cannot see: a discrete GPU without resizable BAR also offers a host-visible
// device-local type, but in a 256 MiB window of its memory that cannot hold the network's
// 700 MiB, and reads through it are uncached.
std::optional<std::uint32_t> deviceLocalMemoryType(const VkPhysicalDeviceMemoryProperties& memory,
                                                   std::uint32_t type_bits, VkPhysicalDeviceType device,
                                                   bool map);

// The alignment of every range the allocator hands out: each can be bound as a storage buffer
// or viewed as a texel buffer, so the larger of the two offset alignments, and at least 16 bytes
// (a vec4). Lavapipe asks 16; discrete GPUs ask 64-256 for storage buffers.
VkDeviceSize rangeAlignment(const VkPhysicalDeviceLimits& limits);

class BufferAllocator {
 public:
  explicit BufferAllocator(const Context& context, const AllocatorOptions& options = {});
  ~BufferAllocator();
  BufferAllocator(const BufferAllocator&) = delete;
  BufferAllocator& operator=(const BufferAllocator&) = delete;

  // `bytes` rounded up to a multiple of 16; throws OutOfMemoryError when the device has no room.
  Buffer allocate(VkDeviceSize bytes, MemoryKind kind = MemoryKind::DeviceLocal);
  Buffer allocateFloats(std::size_t count, MemoryKind kind = MemoryKind::DeviceLocal) {
    return allocate(static_cast<VkDeviceSize>(count * sizeof(float)), kind);
  }

  // Host -> buffer and buffer -> host (bytes <= buffer.size, from the start of the range). A
  // mapped buffer is a memcpy; otherwise a staging buffer and a one-shot copy (with the barriers
  // that order it against compute work before and after).
  void upload(const Buffer& dst, const void* data, std::size_t bytes) const;
  void download(const Buffer& src, void* data, std::size_t bytes) const;
  void upload(const Buffer& dst, const std::vector<float>& v) const {
    upload(dst, v.data(), v.size() * sizeof(float));
  }
  std::vector<float> downloadFloats(const Buffer& src) const {
    std::vector<float> v(src.floats());
    download(src, v.data(), v.size() * sizeof(float));
    return v;
  }

  VkDeviceSize alignment() const { return alignment_; }
  std::size_t blockCount() const { return blocks_.size(); }
  VkDeviceSize bytesAllocated() const;  // sum of the blocks' sizes
  void reset();                         // frees every block (all Buffers become invalid)

 private:
  struct Block {
    VkDeviceMemory memory = VK_NULL_HANDLE;
    VkBuffer buffer = VK_NULL_HANDLE;
    VkDeviceSize size = 0, used = 0;
    void* mapped = nullptr;
    MemoryKind kind = MemoryKind::DeviceLocal;
  };
  Block createBlock(VkDeviceSize size, MemoryKind kind);
  void destroyBlock(Block& b);
  struct Staging;
  void copyViaStaging(const Buffer& device_buffer, void* host, std::size_t bytes,
                      bool to_device) const;
  void submitCopy(const Buffer& device_buffer, const Staging& staging, std::size_t bytes, bool to_device) const;

  const Context& ctx_;
  AllocatorOptions options_;
  VkDeviceSize alignment_ = 16;
  std::vector<Block> blocks_;
  // The staging buffer of the copies to and from unmapped buffers, kept (grown when a copy
  // needs more): a discrete GPU reads each frame's disparity back through it.
  mutable std::unique_ptr<Staging> staging_;
  mutable std::mutex staging_mutex_;
};

}  // namespace cnnsvo::gpu
