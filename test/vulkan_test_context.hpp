#pragma once
// The Vulkan context the GPU tests share (one per process: ctest runs each test in its own),
// created with the Khronos validation layer when it is installed. A test fixture skips with the
// reason when there is no device, and fails on any validation message.
#include <gtest/gtest.h>

#include <memory>
#include <string>

#include "cnnsvo/gpu/context.hpp"
#include "cnnsvo/gpu/error.hpp"

namespace cnnsvo::test {

struct SharedVulkanContext {
  std::unique_ptr<gpu::Context> context;
  std::string skip_reason;  // why there is none
};

inline SharedVulkanContext& sharedVulkanContext() {
  static SharedVulkanContext shared = [] {
    SharedVulkanContext s;
    try {
      gpu::ContextOptions o;
      o.validation = true;
      o.print_device = false;
      s.context = std::make_unique<gpu::Context>(o);
    } catch (const gpu::NoDeviceError& e) {
      s.skip_reason = e.what();
    }
    return s;
  }();
  return shared;
}

class ValidatedVulkanTest : public ::testing::Test {
 protected:
  void SetUp() override {
    ctx_ = sharedVulkanContext().context.get();
    if (!ctx_) GTEST_SKIP() << "no Vulkan device: " << sharedVulkanContext().skip_reason;
    ctx_->clearValidationMessages();
  }
  void TearDown() override {
    if (!ctx_) return;
    const auto msgs = ctx_->validationMessages();
    for (const auto& m : msgs) ADD_FAILURE() << m;
    EXPECT_EQ(msgs.size(), 0u) << "validation messages";
  }
  gpu::Context* ctx_ = nullptr;
};

}  // namespace cnnsvo::test
