#pragma once
// Errors of the Vulkan compute engine. Every Vulkan call is checked; the result decides the type
// so callers can react (fall back to --cpu, free memory) without parsing messages.
#include <vulkan/vulkan.h>

#include <stdexcept>
#include <string>

namespace cnnsvo::gpu {

class VulkanError : public std::runtime_error {
 public:
  VulkanError(const std::string& what, VkResult result = VK_ERROR_UNKNOWN)
      : std::runtime_error(what), result_(result) {}
  VkResult result() const { return result_; }

 private:
  VkResult result_;
};

// No Vulkan driver or no usable device: the message names the fix.
class NoDeviceError : public VulkanError {
 public:
  explicit NoDeviceError(const std::string& what)
      : VulkanError(what, VK_ERROR_INITIALIZATION_FAILED) {}
};
class DeviceLostError : public VulkanError {
 public:
  explicit DeviceLostError(const std::string& what) : VulkanError(what, VK_ERROR_DEVICE_LOST) {}
};
class OutOfMemoryError : public VulkanError {
 public:
  OutOfMemoryError(const std::string& what, VkResult r) : VulkanError(what, r) {}
};
// The GPU did not finish a submission within the allowed time (no hang: we stop waiting).
class TimeoutError : public VulkanError {
 public:
  explicit TimeoutError(const std::string& what) : VulkanError(what, VK_TIMEOUT) {}
};

const char* resultName(VkResult r);
// Throws the matching error type when r is not VK_SUCCESS; `what` names the call.
void check(VkResult r, const char* what);

// The one line printed when there is no Vulkan at all.
inline constexpr const char* kNoDeviceFix = "install mesa-vulkan-drivers, or run the network's C++ twin (cnnsvo --depth cpu, cnnsvo-depth --cpu)";

}  // namespace cnnsvo::gpu
