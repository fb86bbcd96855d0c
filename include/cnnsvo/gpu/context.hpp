#pragma once
// Vulkan instance, physical device selection, one compute queue and a command pool.
#include <vulkan/vulkan.h>

#include <atomic>
#include <cstdint>
#include <functional>
#include <memory>
#include <mutex>
#include <optional>
#include <string>
#include <vector>

#include "cnnsvo/gpu/error.hpp"

namespace cnnsvo::gpu {

struct DeviceInfo {
  std::uint32_t index = 0;  // position in vkEnumeratePhysicalDevices order (--device N)
  std::string name;
  VkPhysicalDeviceType type = VK_PHYSICAL_DEVICE_TYPE_OTHER;
  std::uint32_t api_version = 0;
  bool has_compute_queue = false;
};
const char* deviceTypeName(VkPhysicalDeviceType t);
// "0: llvmpipe (LLVM 15.0.6, 256 bits) [cpu, Vulkan 1.1.230]"
std::string describe(const DeviceInfo& d);

// Every Vulkan device of the system (an empty list when there is no driver). Never throws for
// a missing driver.
std::vector<DeviceInfo> listDevices();

struct ContextOptions {
  // Enable VK_LAYER_KHRONOS_validation and a debug-utils messenger when both are available
  // (silently without them; Context::validationEnabled() tells).
  bool validation = false;
  // Explicit device (listDevices() index); otherwise discrete > integrated > virtual > CPU.
  std::optional<std::uint32_t> device_index;
  // Print "gpu: device N: NAME (type)" to stderr once the device is chosen.
  bool print_device = true;
  // Longest wait for one submission before TimeoutError (lavapipe runs the whole network in
  // seconds; a hung GPU must not hang the program).
  std::uint64_t fence_timeout_ns = 120'000'000'000ull;
};

class Context {
 public:
  explicit Context(const ContextOptions& options = {});
  ~Context();
  Context(const Context&) = delete;
  Context& operator=(const Context&) = delete;

  VkInstance instance() const { return instance_; }
  VkPhysicalDevice physicalDevice() const { return physical_; }
  VkDevice device() const { return device_; }
  VkQueue queue() const { return queue_; }
  std::uint32_t queueFamily() const { return queue_family_; }
  VkCommandPool commandPool() const { return command_pool_; }
  const DeviceInfo& deviceInfo() const { return info_; }
  const VkPhysicalDeviceLimits& limits() const { return properties_.limits; }
  const VkPhysicalDeviceMemoryProperties& memoryProperties() const { return memory_; }
  std::uint64_t fenceTimeoutNs() const { return options_.fence_timeout_ns; }
  // vkCmdDispatchBase (core in Vulkan 1.1): a grid larger than maxComputeWorkGroupCount is
  // recorded as several dispatches, each starting where the last ended.
  bool dispatchBaseSupported() const { return info_.api_version >= VK_API_VERSION_1_1; }

  // Timestamps on the compute queue: supported when timestampValidBits > 0.
  bool timestampsSupported() const { return timestamp_valid_bits_ > 0; }
  std::uint32_t timestampValidBits() const { return timestamp_valid_bits_; }
  double timestampPeriodNs() const { return properties_.limits.timestampPeriod; }

  // Validation: counts messages of severity warning or error (any type); the texts are kept.
  bool validationEnabled() const { return messenger_ != VK_NULL_HANDLE; }
  std::size_t validationMessageCount() const;
  std::vector<std::string> validationMessages() const;
  void clearValidationMessages();

  // A memory type with all `required` flags among `type_bits`, preferring one that also has
  // `preferred`; nullopt when none.
  std::optional<std::uint32_t> findMemoryType(std::uint32_t type_bits,
                                              VkMemoryPropertyFlags required,
                                              VkMemoryPropertyFlags preferred = 0) const;

  // Records `record` into a fresh command buffer, submits it and waits (fence with timeout).
  void submitAndWait(const std::function<void(VkCommandBuffer)>& record) const;
  // Waits for `fence` with the context's timeout; maps device loss / timeout to exceptions.
  void waitFence(VkFence fence, const char* what) const;
  // A submission did not finish within the timeout: its work may still run, so nothing it may
  // use is freed from then on (buffers, command buffers, the device are left to the driver at
  // exit) and nothing waits on the device without a bound.
  bool hung() const { return hung_; }
  // Throws TimeoutError while the context is hung: a later submission would only queue behind
  // the work that did not finish and wait the whole timeout again. Once that work has finished
  // after all (its fence signalled), the context is no longer hung and this returns.
  void refuseIfHung(const char* what) const;

 private:
  void destroy();
  void destroyMessenger();
  static VKAPI_ATTR VkBool32 VKAPI_CALL debugCallback(
      VkDebugUtilsMessageSeverityFlagBitsEXT severity, VkDebugUtilsMessageTypeFlagsEXT type,
      const VkDebugUtilsMessengerCallbackDataEXT* data, void* user);

  ContextOptions options_;
  VkInstance instance_ = VK_NULL_HANDLE;
  VkDebugUtilsMessengerEXT messenger_ = VK_NULL_HANDLE;
  VkPhysicalDevice physical_ = VK_NULL_HANDLE;
  VkDevice device_ = VK_NULL_HANDLE;
  VkQueue queue_ = VK_NULL_HANDLE;
  std::uint32_t queue_family_ = 0;
  VkCommandPool command_pool_ = VK_NULL_HANDLE;
  DeviceInfo info_;
  VkPhysicalDeviceProperties properties_{};
  VkPhysicalDeviceMemoryProperties memory_{};
  std::uint32_t timestamp_valid_bits_ = 0;

  mutable std::mutex messages_mutex_;
  std::vector<std::string> messages_;
  mutable std::atomic<bool> hung_{false};
  // The fence of the submission that timed out (never destroyed while hung: its owner leaves it
  // to the driver), asked by refuseIfHung whether the work finished after all.
  mutable VkFence hung_fence_ = VK_NULL_HANDLE;
};

}  // namespace cnnsvo::gpu
