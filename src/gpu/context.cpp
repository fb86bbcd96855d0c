#include "cnnsvo/gpu/context.hpp"

#include <algorithm>
#include <cstring>
#include <iostream>

namespace cnnsvo::gpu {

const char* resultName(VkResult r) {
  switch (r) {
#define CNNSVO_CASE(x) \
  case x: return #x;
    CNNSVO_CASE(VK_SUCCESS)
    CNNSVO_CASE(VK_NOT_READY)
    CNNSVO_CASE(VK_TIMEOUT)
    CNNSVO_CASE(VK_INCOMPLETE)
    CNNSVO_CASE(VK_ERROR_OUT_OF_HOST_MEMORY)
    CNNSVO_CASE(VK_ERROR_OUT_OF_DEVICE_MEMORY)
    CNNSVO_CASE(VK_ERROR_INITIALIZATION_FAILED)
    CNNSVO_CASE(VK_ERROR_DEVICE_LOST)
    CNNSVO_CASE(VK_ERROR_MEMORY_MAP_FAILED)
    CNNSVO_CASE(VK_ERROR_LAYER_NOT_PRESENT)
    CNNSVO_CASE(VK_ERROR_EXTENSION_NOT_PRESENT)
    CNNSVO_CASE(VK_ERROR_FEATURE_NOT_PRESENT)
    CNNSVO_CASE(VK_ERROR_INCOMPATIBLE_DRIVER)
    CNNSVO_CASE(VK_ERROR_TOO_MANY_OBJECTS)
    CNNSVO_CASE(VK_ERROR_FORMAT_NOT_SUPPORTED)
    CNNSVO_CASE(VK_ERROR_FRAGMENTED_POOL)
    CNNSVO_CASE(VK_ERROR_OUT_OF_POOL_MEMORY)
    CNNSVO_CASE(VK_ERROR_UNKNOWN)
#undef CNNSVO_CASE
    default: return "VkResult(other)";
  }
}

void check(VkResult r, const char* what) {
  if (r == VK_SUCCESS) return;
  const std::string msg = std::string(what) + " failed: " + resultName(r);
  switch (r) {
    case VK_ERROR_DEVICE_LOST: throw DeviceLostError(msg + " (the GPU reset or crashed)");
    case VK_ERROR_OUT_OF_DEVICE_MEMORY:
    case VK_ERROR_OUT_OF_HOST_MEMORY:
    case VK_ERROR_OUT_OF_POOL_MEMORY: throw OutOfMemoryError(msg, r);
    case VK_TIMEOUT: throw TimeoutError(msg);
    default: throw VulkanError(msg, r);
  }
}

const char* deviceTypeName(VkPhysicalDeviceType t) {
  switch (t) {
    case VK_PHYSICAL_DEVICE_TYPE_DISCRETE_GPU: return "discrete";
    case VK_PHYSICAL_DEVICE_TYPE_INTEGRATED_GPU: return "integrated";
    case VK_PHYSICAL_DEVICE_TYPE_VIRTUAL_GPU: return "virtual";
    case VK_PHYSICAL_DEVICE_TYPE_CPU: return "cpu";
    default: return "other";
  }
}

std::string describe(const DeviceInfo& d) {
  return std::to_string(d.index) + ": " + d.name + " [" + deviceTypeName(d.type) + ", Vulkan " +
         std::to_string(VK_API_VERSION_MAJOR(d.api_version)) + "." +
         std::to_string(VK_API_VERSION_MINOR(d.api_version)) + "." +
         std::to_string(VK_API_VERSION_PATCH(d.api_version)) +
         (d.has_compute_queue ? "" : ", no compute queue") + "]";
}

namespace {

constexpr const char* kValidationLayer = "VK_LAYER_KHRONOS_validation";

std::optional<std::uint32_t> computeQueueFamily(VkPhysicalDevice pd) {
  std::uint32_t n = 0;
  vkGetPhysicalDeviceQueueFamilyProperties(pd, &n, nullptr);
  std::vector<VkQueueFamilyProperties> families(n);
  vkGetPhysicalDeviceQueueFamilyProperties(pd, &n, families.data());
  // Prefer a compute-only family (async compute on discrete GPUs), else any with compute.
  std::optional<std::uint32_t> any;
  for (std::uint32_t i = 0; i < n; ++i) {
    if (!(families[i].queueFlags & VK_QUEUE_COMPUTE_BIT)) continue;
    if (!(families[i].queueFlags & VK_QUEUE_GRAPHICS_BIT)) return i;
    if (!any) any = i;
  }
  return any;
}

DeviceInfo infoOf(VkPhysicalDevice pd, std::uint32_t index) {
  VkPhysicalDeviceProperties p{};
  vkGetPhysicalDeviceProperties(pd, &p);
  DeviceInfo d;
  d.index = index;
  d.name = p.deviceName;
  d.type = p.deviceType;
  d.api_version = p.apiVersion;
  d.has_compute_queue = computeQueueFamily(pd).has_value();
  return d;
}

int typeRank(VkPhysicalDeviceType t) {
  switch (t) {
    case VK_PHYSICAL_DEVICE_TYPE_DISCRETE_GPU: return 0;
    case VK_PHYSICAL_DEVICE_TYPE_INTEGRATED_GPU: return 1;
    case VK_PHYSICAL_DEVICE_TYPE_VIRTUAL_GPU: return 2;
    case VK_PHYSICAL_DEVICE_TYPE_CPU: return 3;
    default: return 4;
  }
}

VkInstance createBareInstance(const std::vector<const char*>& layers,
                              const std::vector<const char*>& extensions, const void* next) {
  VkApplicationInfo app{};
  app.sType = VK_STRUCTURE_TYPE_APPLICATION_INFO;
  app.pApplicationName = "cnnsvo";
  app.pEngineName = "cnnsvo";
  app.apiVersion = VK_API_VERSION_1_1;
  VkInstanceCreateInfo ci{};
  ci.sType = VK_STRUCTURE_TYPE_INSTANCE_CREATE_INFO;
  ci.pNext = next;
  ci.pApplicationInfo = &app;
  ci.enabledLayerCount = static_cast<std::uint32_t>(layers.size());
  ci.ppEnabledLayerNames = layers.data();
  ci.enabledExtensionCount = static_cast<std::uint32_t>(extensions.size());
  ci.ppEnabledExtensionNames = extensions.data();
  VkInstance inst = VK_NULL_HANDLE;
  const VkResult r = vkCreateInstance(&ci, nullptr, &inst);
  if (r == VK_ERROR_INCOMPATIBLE_DRIVER || r == VK_ERROR_INITIALIZATION_FAILED)
    throw NoDeviceError(std::string("no Vulkan driver (vkCreateInstance: ") + resultName(r) +
                        "): " + kNoDeviceFix);
  check(r, "vkCreateInstance");
  return inst;
}

// A driver that is installed while its GPU is absent answers the enumeration with
// VK_ERROR_INITIALIZATION_FAILED: no device, with the fix.
void checkDevicePresent(VkResult r, const char* what) {
  if (r == VK_ERROR_INITIALIZATION_FAILED)
    throw NoDeviceError(std::string("no usable Vulkan device (") + what + ": " + resultName(r) + "): " +
                        kNoDeviceFix);
  check(r, what);
}

std::vector<VkPhysicalDevice> physicalDevices(VkInstance inst) {
  std::uint32_t n = 0;
  checkDevicePresent(vkEnumeratePhysicalDevices(inst, &n, nullptr), "vkEnumeratePhysicalDevices");
  std::vector<VkPhysicalDevice> v(n);
  if (n) checkDevicePresent(vkEnumeratePhysicalDevices(inst, &n, v.data()), "vkEnumeratePhysicalDevices");
  v.resize(n);
  return v;
}

bool layerAvailable(const char* name) {
  std::uint32_t n = 0;
  if (vkEnumerateInstanceLayerProperties(&n, nullptr) != VK_SUCCESS) return false;
  std::vector<VkLayerProperties> v(n);
  if (vkEnumerateInstanceLayerProperties(&n, v.data()) != VK_SUCCESS) return false;
  return std::any_of(v.begin(), v.begin() + n,
                     [&](const VkLayerProperties& l) { return std::strcmp(l.layerName, name) == 0; });
}

bool instanceExtensionAvailable(const char* name, const char* layer) {
  std::uint32_t n = 0;
  if (vkEnumerateInstanceExtensionProperties(layer, &n, nullptr) != VK_SUCCESS) return false;
  std::vector<VkExtensionProperties> v(n);
  if (vkEnumerateInstanceExtensionProperties(layer, &n, v.data()) != VK_SUCCESS) return false;
  return std::any_of(v.begin(), v.begin() + n, [&](const VkExtensionProperties& e) {
    return std::strcmp(e.extensionName, name) == 0;
  });
}

}  // namespace

std::vector<DeviceInfo> listDevices() {
  VkInstance inst = VK_NULL_HANDLE;
  try {
    inst = createBareInstance({}, {}, nullptr);
  } catch (const VulkanError&) {
    return {};
  }
  std::vector<DeviceInfo> out;
  try {
    const auto pds = physicalDevices(inst);
    for (std::uint32_t i = 0; i < pds.size(); ++i) out.push_back(infoOf(pds[i], i));
  } catch (const VulkanError&) {
    out.clear();
  }
  vkDestroyInstance(inst, nullptr);
  return out;
}

VKAPI_ATTR VkBool32 VKAPI_CALL Context::debugCallback(
    VkDebugUtilsMessageSeverityFlagBitsEXT severity, VkDebugUtilsMessageTypeFlagsEXT /*type*/,
    const VkDebugUtilsMessengerCallbackDataEXT* data, void* user) {
  if (severity < VK_DEBUG_UTILS_MESSAGE_SEVERITY_WARNING_BIT_EXT) return VK_FALSE;
  auto* self = static_cast<Context*>(user);
  const char* level =
      severity >= VK_DEBUG_UTILS_MESSAGE_SEVERITY_ERROR_BIT_EXT ? "error" : "warning";
  std::string msg = std::string("validation ") + level + ": " +
                    (data && data->pMessage ? data->pMessage : "(no message)");
  std::lock_guard<std::mutex> lock(self->messages_mutex_);
  self->messages_.push_back(std::move(msg));
  return VK_FALSE;
}

Context::Context(const ContextOptions& options) : options_(options) {
  std::vector<const char*> layers, extensions;
  bool want_messenger = false;
  if (options.validation && layerAvailable(kValidationLayer)) {
    layers.push_back(kValidationLayer);
    if (instanceExtensionAvailable(VK_EXT_DEBUG_UTILS_EXTENSION_NAME, nullptr) ||
        instanceExtensionAvailable(VK_EXT_DEBUG_UTILS_EXTENSION_NAME, kValidationLayer)) {
      extensions.push_back(VK_EXT_DEBUG_UTILS_EXTENSION_NAME);
      want_messenger = true;
    }
  }
  VkDebugUtilsMessengerCreateInfoEXT mci{};
  mci.sType = VK_STRUCTURE_TYPE_DEBUG_UTILS_MESSENGER_CREATE_INFO_EXT;
  mci.messageSeverity = VK_DEBUG_UTILS_MESSAGE_SEVERITY_WARNING_BIT_EXT |
                        VK_DEBUG_UTILS_MESSAGE_SEVERITY_ERROR_BIT_EXT;
  mci.messageType = VK_DEBUG_UTILS_MESSAGE_TYPE_GENERAL_BIT_EXT |
                    VK_DEBUG_UTILS_MESSAGE_TYPE_VALIDATION_BIT_EXT |
                    VK_DEBUG_UTILS_MESSAGE_TYPE_PERFORMANCE_BIT_EXT;
  mci.pfnUserCallback = &Context::debugCallback;
  mci.pUserData = this;

  // Synchronization validation too: lavapipe runs dispatches one after another, so a missing
  // barrier gives right results here and wrong ones on a GPU; the layer reports the hazard.
  const VkValidationFeatureEnableEXT sync_validation = VK_VALIDATION_FEATURE_ENABLE_SYNCHRONIZATION_VALIDATION_EXT;
  VkValidationFeaturesEXT features{};
  features.sType = VK_STRUCTURE_TYPE_VALIDATION_FEATURES_EXT;
  features.enabledValidationFeatureCount = 1;
  features.pEnabledValidationFeatures = &sync_validation;
  const bool sync = !layers.empty() &&
                    instanceExtensionAvailable(VK_EXT_VALIDATION_FEATURES_EXTENSION_NAME, kValidationLayer);
  if (sync) {
    extensions.push_back(VK_EXT_VALIDATION_FEATURES_EXTENSION_NAME);
    features.pNext = want_messenger ? &mci : nullptr;
  }
  const void* next = sync ? static_cast<const void*>(&features) : want_messenger ? static_cast<const void*>(&mci) : nullptr;
  // Also chained at creation, so vkCreateInstance/vkDestroyInstance are validated too.
  instance_ = createBareInstance(layers, extensions, next);
  try {
    if (want_messenger) {
      auto create = reinterpret_cast<PFN_vkCreateDebugUtilsMessengerEXT>(
          vkGetInstanceProcAddr(instance_, "vkCreateDebugUtilsMessengerEXT"));
      if (create) check(create(instance_, &mci, nullptr, &messenger_), "vkCreateDebugUtilsMessengerEXT");
    }

    const auto pds = physicalDevices(instance_);
    std::vector<DeviceInfo> infos;
    for (std::uint32_t i = 0; i < pds.size(); ++i) infos.push_back(infoOf(pds[i], i));
    if (options.device_index) {
      const std::uint32_t i = *options.device_index;
      if (i >= infos.size()) {
        std::string list;
        for (const auto& d : infos) list += (list.empty() ? "" : "; ") + describe(d);
        throw NoDeviceError("--device " + std::to_string(i) + ": no such Vulkan device (" +
                            std::to_string(infos.size()) + " present" +
                            (list.empty() ? "" : ": " + list) + ")" +
                            (infos.empty() ? std::string("; ") + kNoDeviceFix : ""));
      }
      if (!infos[i].has_compute_queue)
        throw NoDeviceError("--device " + std::to_string(i) + ": " + describe(infos[i]) +
                            " has no compute queue");
      info_ = infos[i];
    } else {
      const DeviceInfo* best = nullptr;
      for (const auto& d : infos)
        if (d.has_compute_queue && (!best || typeRank(d.type) < typeRank(best->type))) best = &d;
      if (!best) throw NoDeviceError(std::string("no Vulkan device with a compute queue: ") + kNoDeviceFix);
      info_ = *best;
    }
    physical_ = pds[info_.index];
    vkGetPhysicalDeviceProperties(physical_, &properties_);
    vkGetPhysicalDeviceMemoryProperties(physical_, &memory_);
    queue_family_ = *computeQueueFamily(physical_);
    {
      std::uint32_t n = 0;
      vkGetPhysicalDeviceQueueFamilyProperties(physical_, &n, nullptr);
      std::vector<VkQueueFamilyProperties> families(n);
      vkGetPhysicalDeviceQueueFamilyProperties(physical_, &n, families.data());
      timestamp_valid_bits_ = families[queue_family_].timestampValidBits;
    }

    const float priority = 1.0f;
    VkDeviceQueueCreateInfo qci{};
    qci.sType = VK_STRUCTURE_TYPE_DEVICE_QUEUE_CREATE_INFO;
    qci.queueFamilyIndex = queue_family_;
    qci.queueCount = 1;
    qci.pQueuePriorities = &priority;
    VkDeviceCreateInfo dci{};
    dci.sType = VK_STRUCTURE_TYPE_DEVICE_CREATE_INFO;
    dci.queueCreateInfoCount = 1;
    dci.pQueueCreateInfos = &qci;
    // The device is there but its driver could not start it (an NVIDIA kernel module that does
    // not match the driver, say): an error naming it, not "no device", which GPU tests skip on.
    const VkResult created = vkCreateDevice(physical_, &dci, nullptr, &device_);
    if (created == VK_ERROR_INITIALIZATION_FAILED)
      throw VulkanError("vkCreateDevice on " + describe(info_) +
                            ": VK_ERROR_INITIALIZATION_FAILED (the driver could not start the device: check "
                            "its installation and kernel module, or choose another --device)",
                        created);
    check(created, "vkCreateDevice");
    vkGetDeviceQueue(device_, queue_family_, 0, &queue_);

    VkCommandPoolCreateInfo pci{};
    pci.sType = VK_STRUCTURE_TYPE_COMMAND_POOL_CREATE_INFO;
    pci.flags = VK_COMMAND_POOL_CREATE_RESET_COMMAND_BUFFER_BIT;
    pci.queueFamilyIndex = queue_family_;
    check(vkCreateCommandPool(device_, &pci, nullptr, &command_pool_), "vkCreateCommandPool");
  } catch (...) {
    destroy();
    throw;
  }
  if (options.print_device)
    std::cerr << "gpu: device " << describe(info_)
              << (validationEnabled() ? " (validation on)" : "") << "\n";
}

Context::~Context() { destroy(); }

void Context::destroy() {
  if (hung_) {
    // vkDeviceWaitIdle would wait for the hung work without a bound, and destroying the device
    // (or the instance under it) while work runs is undefined: both go with the process. The
    // messenger goes now: its callback points at this object.
    std::cerr << "gpu: a submission timed out; the device is left to the driver\n";
    destroyMessenger();
    return;
  }
  if (device_) {
    vkDeviceWaitIdle(device_);
    if (command_pool_) vkDestroyCommandPool(device_, command_pool_, nullptr);
    vkDestroyDevice(device_, nullptr);
  }
  command_pool_ = VK_NULL_HANDLE;
  device_ = VK_NULL_HANDLE;
  if (messenger_) {
    // Messages nobody collected (e.g. objects leaked at vkDestroyDevice): say so.
    std::lock_guard<std::mutex> lock(messages_mutex_);
    if (!messages_.empty())
      std::cerr << "gpu: " << messages_.size() << " uncollected validation message(s):\n";
    for (const auto& m : messages_) std::cerr << "  " << m << "\n";
  }
  destroyMessenger();
  if (instance_) vkDestroyInstance(instance_, nullptr);
  instance_ = VK_NULL_HANDLE;
}

void Context::destroyMessenger() {
  if (messenger_) {
    auto destroy = reinterpret_cast<PFN_vkDestroyDebugUtilsMessengerEXT>(
        vkGetInstanceProcAddr(instance_, "vkDestroyDebugUtilsMessengerEXT"));
    if (destroy) destroy(instance_, messenger_, nullptr);
  }
  messenger_ = VK_NULL_HANDLE;
}

std::size_t Context::validationMessageCount() const {
  std::lock_guard<std::mutex> lock(messages_mutex_);
  return messages_.size();
}
std::vector<std::string> Context::validationMessages() const {
  std::lock_guard<std::mutex> lock(messages_mutex_);
  return messages_;
}
void Context::clearValidationMessages() {
  std::lock_guard<std::mutex> lock(messages_mutex_);
  messages_.clear();
}

std::optional<std::uint32_t> Context::findMemoryType(std::uint32_t type_bits,
                                                     VkMemoryPropertyFlags required,
                                                     VkMemoryPropertyFlags preferred) const {
  std::optional<std::uint32_t> fallback;
  for (std::uint32_t i = 0; i < memory_.memoryTypeCount; ++i) {
    if (!(type_bits & (1u << i))) continue;
    const VkMemoryPropertyFlags f = memory_.memoryTypes[i].propertyFlags;
    if ((f & required) != required) continue;
    if ((f & preferred) == preferred) return i;
    if (!fallback) fallback = i;
  }
  return fallback;
}

void Context::waitFence(VkFence fence, const char* what) const {
  const VkResult r = vkWaitForFences(device_, 1, &fence, VK_TRUE, options_.fence_timeout_ns);
  if (r == VK_TIMEOUT) {
    hung_fence_ = fence;
    hung_ = true;
    throw TimeoutError(std::string(what) + ": the GPU did not finish within " +
                       std::to_string(options_.fence_timeout_ns / 1'000'000'000ull) + " s");
  }
  check(r, what);
}

void Context::refuseIfHung(const char* what) const {
  // The queue runs its submissions in order: the timed-out one done, all before it are too.
  if (hung_ && hung_fence_ && vkGetFenceStatus(device_, hung_fence_) == VK_SUCCESS) {
    hung_fence_ = VK_NULL_HANDLE;
    hung_ = false;
  }
  if (hung_)
    throw TimeoutError(std::string(what) + ": refused, an earlier submission did not finish within " +
                       std::to_string(options_.fence_timeout_ns / 1'000'000'000ull) +
                       " s and the device is taken as hung");
}

void Context::submitAndWait(const std::function<void(VkCommandBuffer)>& record) const {
  refuseIfHung("one-shot submission");
  VkCommandBufferAllocateInfo ai{};
  ai.sType = VK_STRUCTURE_TYPE_COMMAND_BUFFER_ALLOCATE_INFO;
  ai.commandPool = command_pool_;
  ai.level = VK_COMMAND_BUFFER_LEVEL_PRIMARY;
  ai.commandBufferCount = 1;
  VkCommandBuffer cmd = VK_NULL_HANDLE;
  check(vkAllocateCommandBuffers(device_, &ai, &cmd), "vkAllocateCommandBuffers");
  VkFence fence = VK_NULL_HANDLE;
  auto cleanup = [&] {
    if (fence) vkDestroyFence(device_, fence, nullptr);
    vkFreeCommandBuffers(device_, command_pool_, 1, &cmd);
  };
  try {
    VkCommandBufferBeginInfo bi{};
    bi.sType = VK_STRUCTURE_TYPE_COMMAND_BUFFER_BEGIN_INFO;
    bi.flags = VK_COMMAND_BUFFER_USAGE_ONE_TIME_SUBMIT_BIT;
    check(vkBeginCommandBuffer(cmd, &bi), "vkBeginCommandBuffer");
    record(cmd);
    check(vkEndCommandBuffer(cmd), "vkEndCommandBuffer");
    VkFenceCreateInfo fci{};
    fci.sType = VK_STRUCTURE_TYPE_FENCE_CREATE_INFO;
    check(vkCreateFence(device_, &fci, nullptr, &fence), "vkCreateFence");
    VkSubmitInfo si{};
    si.sType = VK_STRUCTURE_TYPE_SUBMIT_INFO;
    si.commandBufferCount = 1;
    si.pCommandBuffers = &cmd;
    check(vkQueueSubmit(queue_, 1, &si, fence), "vkQueueSubmit");
    waitFence(fence, "one-shot submission");
  } catch (...) {
    // A timed-out command buffer may still be pending: do not free it under the GPU.
    if (hung_ || (fence && vkGetFenceStatus(device_, fence) == VK_NOT_READY)) throw;
    cleanup();
    throw;
  }
  cleanup();
}

}  // namespace cnnsvo::gpu
