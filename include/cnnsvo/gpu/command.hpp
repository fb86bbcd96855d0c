#pragma once
// One command buffer recording a sequence of compute dispatches, submitted with a fence.
//
// Barriers are derived from what each dispatch declares it reads and writes: before a dispatch
// that reads or writes a range written since the last barrier (RAW, WAW), a compute->compute
// buffer memory barrier; before one that writes a range read since then (WAR), an execution
// barrier. Either barrier makes every write since the last one visible (the next dispatches
// are ordered after it). The end of the sequence makes every shader write visible to the host. Timestamps are
// written around every dispatch (a named entry each) when the queue supports them.
// A recorded sequence can be submitted many times (benchmarks re-run it without re-recording).
#include <vulkan/vulkan.h>

#include <cstdint>
#include <span>
#include <string>
#include <vector>

#include "cnnsvo/gpu/buffer.hpp"
#include "cnnsvo/gpu/context.hpp"
#include "cnnsvo/gpu/pipeline.hpp"

namespace cnnsvo::gpu {

enum class Access { Read, Write, ReadWrite };

// A binding is a storage buffer, or (texel != None) a read-only uniform texel buffer, a
// `samplerBuffer` in GLSL: its loads go through the texel-fetch path, which on lavapipe gathers
// without the per-invocation loop of a storage-buffer load (see shaders/README.md).
enum class TexelFormat { None, R32Float, Rgba32Float };

struct Binding {
  Buffer buffer;
  Access access = Access::Read;
  TexelFormat texel = TexelFormat::None;
};

struct DispatchTiming {
  std::string name;
  double ms = 0.0;
};

class CommandSequence {
 public:
  // max_dispatches bounds the timestamp query pool (two queries per dispatch).
  explicit CommandSequence(const Context& context, std::uint32_t max_dispatches = 1024);
  ~CommandSequence();
  CommandSequence(const CommandSequence&) = delete;
  CommandSequence& operator=(const CommandSequence&) = delete;

  // Starts recording (discarding an earlier recording).
  void begin();
  // bindings[i] goes to binding i of the pipeline; push_bytes must equal the pipeline's size.
  void dispatch(const ComputePipeline& pipeline, std::span<const Binding> bindings,
                const void* push, std::uint32_t push_bytes, std::uint32_t groups_x,
                std::uint32_t groups_y, std::uint32_t groups_z, std::string name);
  // Ends recording.
  void end();
  // Submits the recorded buffer and waits for it (context's fence timeout); then timings() holds
  // this run's per-dispatch times.
  void submit();

  bool recording() const { return recording_; }
  std::size_t dispatchCount() const { return names_.size(); }
  std::size_t barrierCount() const { return barriers_; }
  // Buffer memory barriers in those (one per earlier write a barrier made visible).
  std::size_t bufferBarrierCount() const { return buffer_barriers_; }
  // Dispatches over the device's workgroup counts are recorded in chunks: the chunks recorded
  // (0 when every grid fitted).
  std::size_t splitChunkCount() const { return split_dispatches_; }
  bool timestampsSupported() const { return query_pool_ != VK_NULL_HANDLE; }
  // Per dispatch of the last submit(), in recording order; empty when timestamps are unsupported.
  const std::vector<DispatchTiming>& timings() const { return timings_; }
  double totalMs() const;  // sum of timings()

 private:
  struct Range {
    VkBuffer buffer;
    VkDeviceSize offset, size;
    bool overlaps(const Range& o) const {
      return buffer == o.buffer && offset < o.offset + o.size && o.offset < offset + size;
    }
  };
  VkDescriptorSet allocateSet(VkDescriptorSetLayout layout, std::uint32_t bindings);
  void checkTexelBinding(const Binding& binding, const std::string& name) const;
  VkBufferView createView(const Binding& binding);  // kept until the next begin()
  void recordGrid(std::uint32_t groups_x, std::uint32_t groups_y, std::uint32_t groups_z);

  const Context& ctx_;
  VkCommandBuffer cmd_ = VK_NULL_HANDLE;
  VkFence fence_ = VK_NULL_HANDLE;
  VkQueryPool query_pool_ = VK_NULL_HANDLE;
  std::uint32_t max_dispatches_;
  std::vector<VkDescriptorPool> pools_;
  std::vector<VkBufferView> views_;  // texel-buffer views of the current recording
  std::uint32_t sets_in_last_pool_ = 0;
  std::vector<Range> pending_writes_, pending_reads_;
  std::vector<std::string> names_;
  std::vector<DispatchTiming> timings_;
  std::size_t barriers_ = 0, buffer_barriers_ = 0, split_dispatches_ = 0;
  bool recording_ = false, recorded_ = false;
  bool in_flight_ = false;  // submitted and not yet seen complete (a timed-out wait)
};

}  // namespace cnnsvo::gpu
