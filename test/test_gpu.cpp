// The Vulkan compute engine (gpu module) and every shader against its CPU twin (kernels/), on
// whatever device the machine has (lavapipe in CI). The Khronos validation layer is enabled
// when installed and any validation message fails the test. Without a Vulkan device the GPU
// tests skip, saying why.
#include <gtest/gtest.h>

#include "vulkan_test_context.hpp"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdint>
#include <cstdlib>
#include <cstring>
#include <functional>
#include <iostream>
#include <memory>
#include <random>
#include <string>
#include <vector>

#include "cnnsvo/gpu/buffer.hpp"
#include "cnnsvo/gpu/command.hpp"
#include "cnnsvo/gpu/context.hpp"
#include "cnnsvo/gpu/ops.hpp"
#include "cnnsvo/gpu/shaders.hpp"
#include "kernels/conv2d.hpp"
#include "kernels/maxpool.hpp"
#include "kernels/upsample.hpp"
#include "kernels/input_prep.hpp"
#include "kernels/winograd.hpp"

namespace gpu = cnnsvo::gpu;
namespace k = cnnsvo::kernels;

namespace {

// A quiet NaN with a recognisable payload: unwritten outputs stay exactly this.
constexpr std::uint32_t kPoisonBits = 0x7fc0dead;
float poison() {
  float f;
  std::memcpy(&f, &kPoisonBits, sizeof f);
  return f;
}
bool isPoison(float f) {
  std::uint32_t b;
  std::memcpy(&b, &f, sizeof b);
  return b == kPoisonBits;
}

void fillUniform(std::vector<float>& v, std::uint32_t seed, float lo, float hi) {
  std::mt19937 rng(seed);
  std::uniform_real_distribution<float> d(lo, hi);
  for (auto& x : v) x = d(rng);
}

k::ConvWeights randomWeights(int kernel, int cin, int cout, std::uint32_t seed) {
  k::ConvWeights w(kernel, cin, cout);
  const float a = std::sqrt(6.0f / static_cast<float>(kernel * kernel * cin));  // He-uniform
  fillUniform(w.hwio, seed, -a, a);
  fillUniform(w.bias, seed + 1, -0.1f, 0.1f);
  return w;
}

// sqrt(sum (a - b)^2 / sum b^2); NaN when any value is NaN (so a poisoned element fails).
double relL2(const float* a, const float* b, std::size_t n) {
  double num = 0, den = 0;
  for (std::size_t i = 0; i < n; ++i) {
    const double d = static_cast<double>(a[i]) - b[i];
    num += d * d;
    den += static_cast<double>(b[i]) * b[i];
  }
  return den > 0 ? std::sqrt(num / den) : std::sqrt(num);
}

class GpuTest : public cnnsvo::test::ValidatedVulkanTest {
 protected:
  void SetUp() override {
    ValidatedVulkanTest::SetUp();
    if (!ctx_) return;
    alloc_ = std::make_unique<gpu::BufferAllocator>(*ctx_);
    ops_ = std::make_unique<gpu::Operations>(*ctx_);
  }
  void TearDown() override {
    ops_.reset();
    alloc_.reset();
    ValidatedVulkanTest::TearDown();
  }

  gpu::Buffer upload(const std::vector<float>& v) {
    auto b = alloc_->allocateFloats(v.size());
    alloc_->upload(b, v);
    return b;
  }
  gpu::Buffer poisoned(std::size_t n) { return upload(std::vector<float>(n, poison())); }

  std::unique_ptr<gpu::BufferAllocator> alloc_;
  std::unique_ptr<gpu::Operations> ops_;
};

// ---------------------------------------------------------------- infrastructure

TEST(GpuShaders, EmbeddedSpirvLookedUpByName) {
  for (const char* name : {"conv2d", "maxpool", "upsample_nearest"}) {
    const auto words = gpu::shaderSpirv(name);
    ASSERT_GT(words.size(), 5u) << name;
    EXPECT_EQ(words[0], 0x07230203u) << name << ": SPIR-V magic";
  }
  EXPECT_GE(gpu::shaderNames().size(), 3u);
  EXPECT_THROW(gpu::shaderSpirv("no_such_shader"), std::out_of_range);
}

TEST(GpuErrors, ResultsMapToTypedExceptions) {
  EXPECT_NO_THROW(gpu::check(VK_SUCCESS, "x"));
  EXPECT_THROW(gpu::check(VK_ERROR_DEVICE_LOST, "x"), gpu::DeviceLostError);
  EXPECT_THROW(gpu::check(VK_ERROR_OUT_OF_DEVICE_MEMORY, "x"), gpu::OutOfMemoryError);
  EXPECT_THROW(gpu::check(VK_ERROR_OUT_OF_HOST_MEMORY, "x"), gpu::OutOfMemoryError);
  EXPECT_THROW(gpu::check(VK_TIMEOUT, "x"), gpu::TimeoutError);
  try {
    gpu::check(VK_ERROR_INITIALIZATION_FAILED, "vkFoo");
    FAIL();
  } catch (const gpu::VulkanError& e) {
    EXPECT_EQ(e.result(), VK_ERROR_INITIALIZATION_FAILED);
    EXPECT_NE(std::string(e.what()).find("vkFoo"), std::string::npos);
  }
}

TEST(GpuContext, NoDriverNamesTheFix) {
  // Point the loader at no driver at all (read at instance creation).
  const char* old_icd = std::getenv("VK_ICD_FILENAMES");
  const std::string saved = old_icd ? old_icd : "";
  setenv("VK_ICD_FILENAMES", "/nonexistent/cnnsvo_no_icd.json", 1);
  bool threw = false;
  std::string what;
  try {
    gpu::ContextOptions o;
    o.print_device = false;
    gpu::Context c(o);
  } catch (const gpu::NoDeviceError& e) {
    threw = true;
    what = e.what();
  }
  if (old_icd) setenv("VK_ICD_FILENAMES", saved.c_str(), 1); else unsetenv("VK_ICD_FILENAMES");
  EXPECT_TRUE(gpu::listDevices().size() > 0 || !cnnsvo::test::sharedVulkanContext().context);
  ASSERT_TRUE(threw);
  EXPECT_NE(what.find(gpu::kNoDeviceFix), std::string::npos) << what;
  EXPECT_EQ(what.find('\n'), std::string::npos) << "one line";
}

TEST_F(GpuTest, DeviceListingAndExplicitIndex) {
  const auto devices = gpu::listDevices();
  ASSERT_FALSE(devices.empty());
  const auto& chosen = ctx_->deviceInfo();
  ASSERT_LT(chosen.index, devices.size());
  EXPECT_EQ(devices[chosen.index].name, chosen.name);
  for (const auto& d : devices) std::cout << "  device " << gpu::describe(d) << "\n";
  // No compute-capable device ranks better than the chosen one.
  auto rank = [](VkPhysicalDeviceType t) {
    return t == VK_PHYSICAL_DEVICE_TYPE_DISCRETE_GPU     ? 0
           : t == VK_PHYSICAL_DEVICE_TYPE_INTEGRATED_GPU ? 1
           : t == VK_PHYSICAL_DEVICE_TYPE_VIRTUAL_GPU    ? 2
           : t == VK_PHYSICAL_DEVICE_TYPE_CPU            ? 3
                                                         : 4;
  };
  for (const auto& d : devices)
    if (d.has_compute_queue) {
      EXPECT_GE(rank(d.type), rank(chosen.type)) << gpu::describe(d);
    }

  gpu::ContextOptions o;
  o.print_device = false;
  o.device_index = chosen.index;
  gpu::Context again(o);
  EXPECT_EQ(again.deviceInfo().name, chosen.name);
  o.device_index = static_cast<std::uint32_t>(devices.size()) + 5;
  try {
    gpu::Context bad(o);
    FAIL() << "out-of-range --device accepted";
  } catch (const gpu::NoDeviceError& e) {
    EXPECT_NE(std::string(e.what()).find("--device"), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find(chosen.name), std::string::npos) << "lists the devices";
  }
}

TEST_F(GpuTest, ValidationMessagesAreCounted) {
  if (!ctx_->validationEnabled()) GTEST_SKIP() << "VK_LAYER_KHRONOS_validation not installed";
  // An invalid flag bit in VkFenceCreateInfo: harmless to the driver, reported by the layer.
  VkFenceCreateInfo fci{};
  fci.sType = VK_STRUCTURE_TYPE_FENCE_CREATE_INFO;
  fci.flags = 0x100;
  VkFence f = VK_NULL_HANDLE;
  vkCreateFence(ctx_->device(), &fci, nullptr, &f);
  if (f) vkDestroyFence(ctx_->device(), f, nullptr);
  EXPECT_GT(ctx_->validationMessageCount(), 0u);
  ctx_->clearValidationMessages();
  EXPECT_EQ(ctx_->validationMessageCount(), 0u);
}

TEST_F(GpuTest, AMissingBarrierIsAValidationMessage) {
  // lavapipe runs commands one after another, so a missing barrier changes no result here:
  // synchronization validation must report it (two fills of one buffer, no barrier between).
  if (!ctx_->validationEnabled()) GTEST_SKIP() << "VK_LAYER_KHRONOS_validation not installed";
  const auto b = alloc_->allocateFloats(64);
  ctx_->submitAndWait([&](VkCommandBuffer cmd) {
    vkCmdFillBuffer(cmd, b.buffer, b.offset, b.size, 0u);
    vkCmdFillBuffer(cmd, b.buffer, b.offset, b.size, 1u);
  });
  const auto messages = ctx_->validationMessages();
  ctx_->clearValidationMessages();
  ASSERT_FALSE(messages.empty()) << "no synchronization validation";
  EXPECT_NE(messages.front().find("SYNC-HAZARD-WRITE-AFTER-WRITE"), std::string::npos) << messages.front();
}

TEST_F(GpuTest, SubAllocationIsAlignedAndDisjoint) {
  // Every range can be bound as a storage buffer and viewed as a texel buffer.
  const VkDeviceSize align = std::max(ctx_->limits().minStorageBufferOffsetAlignment,
                                      ctx_->limits().minTexelBufferOffsetAlignment);
  std::vector<gpu::Buffer> bufs;
  for (int i = 0; i < 50; ++i)
    bufs.push_back(alloc_->allocate(static_cast<VkDeviceSize>(4 + 12 * i)));
  EXPECT_EQ(alloc_->blockCount(), 1u) << "small buffers share one block";
  for (std::size_t i = 0; i < bufs.size(); ++i) {
    EXPECT_EQ(bufs[i].offset % align, 0u);
    EXPECT_EQ(bufs[i].offset % 16, 0u);
    EXPECT_GE(bufs[i].size, static_cast<VkDeviceSize>(4 + 12 * i));
    if (i) {
      EXPECT_EQ(bufs[i].buffer, bufs[0].buffer);
      EXPECT_GE(bufs[i].offset, bufs[i - 1].offset + bufs[i - 1].size);
    }
  }
  const auto big = alloc_->allocate(alloc_->bytesAllocated() + 1024);  // dedicated block
  EXPECT_EQ(alloc_->blockCount(), 2u);
  EXPECT_NE(big.buffer, bufs[0].buffer);
  const auto host = alloc_->allocate(64, gpu::MemoryKind::HostVisible);
  EXPECT_NE(host.mapped, nullptr);
  EXPECT_THROW(alloc_->allocate(0), std::invalid_argument);
}

TEST_F(GpuTest, AnAllocationBeyondTheDeviceIsAnOutOfMemoryErrorAndTheAllocatorLivesOn) {
  VkDeviceSize largest = 0;
  const auto& mp = ctx_->memoryProperties();
  for (std::uint32_t i = 0; i < mp.memoryHeapCount; ++i)
    largest = std::max(largest, mp.memoryHeaps[i].size);
  try {
    alloc_->allocate(largest + (1u << 20));
    ADD_FAILURE() << "allocated more than the largest heap";
  } catch (const gpu::OutOfMemoryError& e) {
    EXPECT_NE(std::string(e.what()).find("MiB"), std::string::npos) << e.what();
  }
  const std::vector<float> v{1.0f, 2.0f, 3.0f};
  const auto b = upload(v);
  const auto back = alloc_->downloadFloats(b);  // the size is rounded up to 16 bytes
  ASSERT_GE(back.size(), v.size());
  EXPECT_EQ(std::vector<float>(back.begin(), back.begin() + 3), v);
}

TEST_F(GpuTest, UploadDownloadRoundTripMappedAndStaged) {
  std::vector<float> v(1000);
  fillUniform(v, 7, -5, 5);
  for (bool map : {true, false}) {
    gpu::AllocatorOptions o;
    o.map_device_local = map;
    o.block_size = 1 << 20;
    gpu::BufferAllocator a(*ctx_, o);
    for (auto kind : {gpu::MemoryKind::DeviceLocal, gpu::MemoryKind::HostVisible}) {
      const auto b = a.allocateFloats(v.size(), kind);
      if (!map && kind == gpu::MemoryKind::DeviceLocal) {
        EXPECT_EQ(b.mapped, nullptr);
      }
      a.upload(b, v);
      const auto back = a.downloadFloats(b);
      ASSERT_GE(back.size(), v.size());
      EXPECT_EQ(0, std::memcmp(back.data(), v.data(), v.size() * sizeof(float)))
          << "map_device_local " << map;
    }
  }
}

namespace {
// A device's memory as vkGetPhysicalDeviceMemoryProperties reports it: heaps (bytes), types
// (flags, heap).
VkPhysicalDeviceMemoryProperties memoryTable(const std::vector<VkDeviceSize>& heaps,
                                             const std::vector<std::pair<VkMemoryPropertyFlags, std::uint32_t>>& types) {
  VkPhysicalDeviceMemoryProperties m{};
  m.memoryHeapCount = std::uint32_t(heaps.size());
  for (size_t i = 0; i < heaps.size(); ++i) m.memoryHeaps[i].size = heaps[i];
  m.memoryTypeCount = std::uint32_t(types.size());
  for (size_t i = 0; i < types.size(); ++i) m.memoryTypes[i] = {types[i].first, types[i].second};
  return m;
}
constexpr VkMemoryPropertyFlags kDev = VK_MEMORY_PROPERTY_DEVICE_LOCAL_BIT;
constexpr VkMemoryPropertyFlags kHost = VK_MEMORY_PROPERTY_HOST_VISIBLE_BIT | VK_MEMORY_PROPERTY_HOST_COHERENT_BIT;
constexpr VkMemoryPropertyFlags kCached = VK_MEMORY_PROPERTY_HOST_CACHED_BIT;
}  // namespace

TEST(GpuMemory, DeviceLocalBlocksTakeTheLargestHeapOnADiscreteGpuAndMappedMemoryWhereItIsTheHosts) {
  constexpr VkDeviceSize GiB = 1ull << 30, MiB = 1ull << 20;
  const auto discrete = VK_PHYSICAL_DEVICE_TYPE_DISCRETE_GPU;
  // A discrete NVIDIA GPU without resizable BAR: VRAM (heap 0), system memory (heap 1) and the
  // 256 MiB BAR window (heap 2), whose type is the only device-local host-visible one.
  const auto no_rebar = memoryTable({80 * GiB, 64 * GiB, 256 * MiB},
                                    {{0, 1}, {kDev, 0}, {kHost, 1}, {kHost | kCached, 1}, {kDev | kHost, 2}});
  for (const bool map : {true, false}) {
    EXPECT_EQ(gpu::deviceLocalMemoryType(no_rebar, 0x1f, discrete, map), 1u) << "not the 256 MiB window";
  }
  // With resizable BAR the host-visible type lies in VRAM's heap: the hidden one is still taken.
  const auto rebar = memoryTable({80 * GiB, 64 * GiB}, {{kDev | kHost, 0}, {kDev, 0}, {kHost | kCached, 1}});
  EXPECT_EQ(gpu::deviceLocalMemoryType(rebar, 0x7, discrete, true), 1u);
  // Only the types a buffer allows count.
  EXPECT_EQ(gpu::deviceLocalMemoryType(no_rebar, 0x1f & ~(1u << 1), discrete, true), 4u);
  EXPECT_EQ(gpu::deviceLocalMemoryType(no_rebar, 0x0c, discrete, true), std::nullopt) << "no device-local type";
  // An integrated GPU (one heap, the host's): the mapped type, unless mapping is turned off.
  const auto integrated = memoryTable({16 * GiB}, {{kDev, 0}, {kDev | kHost, 0}, {kDev | kHost | kCached, 0}});
  EXPECT_EQ(gpu::deviceLocalMemoryType(integrated, 0x7, VK_PHYSICAL_DEVICE_TYPE_INTEGRATED_GPU, true), 1u);
  EXPECT_EQ(gpu::deviceLocalMemoryType(integrated, 0x7, VK_PHYSICAL_DEVICE_TYPE_INTEGRATED_GPU, false), 0u);
  // lavapipe: one type with every flag.
  const auto lavapipe = memoryTable({24 * GiB}, {{kDev | kHost | kCached, 0}});
  EXPECT_EQ(gpu::deviceLocalMemoryType(lavapipe, 0x1, VK_PHYSICAL_DEVICE_TYPE_CPU, true), 0u);
}

TEST(GpuMemory, RangesAreAlignedForTheStricterOfStorageAndTexelBindings) {
  // Lavapipe's 16 hides a discrete GPU's larger storage alignment: a range at a 16-byte offset
  // bound as a storage buffer there is invalid.
  VkPhysicalDeviceLimits limits{};
  limits.minStorageBufferOffsetAlignment = 256;
  limits.minTexelBufferOffsetAlignment = 64;
  EXPECT_EQ(gpu::rangeAlignment(limits), 256u);
  limits.minStorageBufferOffsetAlignment = 32;
  EXPECT_EQ(gpu::rangeAlignment(limits), 64u);
  limits.minStorageBufferOffsetAlignment = 4;
  limits.minTexelBufferOffsetAlignment = 4;
  EXPECT_EQ(gpu::rangeAlignment(limits), 16u) << "a vec4 at least";
}

TEST(GpuContext, ATimedOutSubmissionLeavesWhatItMayStillUseAndTheProgramGoesOn) {
  // A submission that waits for an event the host sets only afterwards cannot finish within a
  // zero timeout, on any driver: it times out, the context says it is hung, and the sequence,
  // pipelines, blocks and device are left to the driver (freeing them under running work is
  // undefined; waiting for it could hang).
  gpu::ContextOptions options;
  options.fence_timeout_ns = 0;
  options.print_device = false;
  std::unique_ptr<gpu::Context> ctx;
  try {
    ctx = std::make_unique<gpu::Context>(options);
  } catch (const gpu::NoDeviceError& e) {
    GTEST_SKIP() << e.what();
  }
  VkEvent event = VK_NULL_HANDLE;
  VkEventCreateInfo eci{};
  eci.sType = VK_STRUCTURE_TYPE_EVENT_CREATE_INFO;
  ASSERT_EQ(vkCreateEvent(ctx->device(), &eci, nullptr, &event), VK_SUCCESS);
  {
    gpu::BufferAllocator alloc(*ctx);
    gpu::Operations ops(*ctx);
    const int C = 8, W = 16, H = 16;
    const auto bx = alloc.allocateFloats(size_t(C) * W * H);
    const auto bo = alloc.allocateFloats(size_t(C) * W * H);
    if (!bx.mapped) GTEST_SKIP() << "uploads to this device are submissions, which a zero timeout fails too";
    const auto L = gpu::uploadConvLayer(alloc, randomWeights(3, C, C, 2), 1, k::Epilogue::Elu,
                                        gpu::MemoryKind::DeviceLocal, gpu::ConvAlgorithm::Direct);
    (void)L;
    gpu::CommandSequence seq(*ctx);
    seq.begin();
    ops.conv2d(seq, L, gpu::TensorSlice::whole(bx, std::uint32_t(C), std::uint32_t(H), std::uint32_t(W)),
               gpu::TensorSlice::whole(bo, std::uint32_t(C), std::uint32_t(H), std::uint32_t(W)), nullptr, "conv3x3");
    seq.end();
    EXPECT_FALSE(ctx->hung());
    EXPECT_THROW(ctx->submitAndWait([&](VkCommandBuffer cmd) {
      vkCmdWaitEvents(cmd, 1, &event, VK_PIPELINE_STAGE_HOST_BIT, VK_PIPELINE_STAGE_TRANSFER_BIT, 0, nullptr, 0,
                      nullptr, 0, nullptr);
    }), gpu::TimeoutError);
    EXPECT_TRUE(ctx->hung());
    // Later work is refused at once (it would queue behind the hung work and wait the whole
    // timeout again, on every keyframe): a timeout that names the refusal.
    for (const auto& submit : std::vector<std::function<void()>>{
             [&] { seq.submit(); }, [&] { ctx->submitAndWait([](VkCommandBuffer) {}); }}) {
      try {
        submit();
        ADD_FAILURE() << "a submission to a hung context was accepted";
      } catch (const gpu::TimeoutError& e) {
        EXPECT_NE(std::string(e.what()).find("refused, an earlier submission did not finish"), std::string::npos)
            << e.what();
      }
    }
    vkSetEvent(ctx->device(), event);  // the work may finish now; nothing it uses was freed
    // Once it has finished after all, the context takes work again.
    ASSERT_EQ(vkDeviceWaitIdle(ctx->device()), VK_SUCCESS);
    EXPECT_NO_THROW(ctx->refuseIfHung("after the late finish"));
    EXPECT_FALSE(ctx->hung());
  }
  ctx.reset();  // returns at once, whatever the queue still runs
}

// ---------------------------------------------------------------- operations vs twins

struct ConvCase {
  int cin, cout, width, height, kernel, stride;
  k::Epilogue epilogue;
  int out_extra_before = 0, out_extra_after = 0;  // channels of the output buffer not written
  int in_extra_before = 0;                        // input is a channel slice of a larger tensor
  int res_extra_before = 0;                       // residual is a channel slice of a larger tensor
};

std::string caseName(const ConvCase& c) {
  return std::to_string(c.cin) + "->" + std::to_string(c.cout) + " " + std::to_string(c.width) +
         "x" + std::to_string(c.height) + " k" + std::to_string(c.kernel) + " s" +
         std::to_string(c.stride) + " " + k::epilogueName(c.epilogue) + " out+" +
         std::to_string(c.out_extra_before) + "/" + std::to_string(c.out_extra_after) + " in+" +
         std::to_string(c.in_extra_before) + " res+" + std::to_string(c.res_extra_before);
}

void PrintTo(const ConvCase& c, std::ostream* os) { *os << caseName(c); }

class GpuConv : public GpuTest, public ::testing::WithParamInterface<ConvCase> {};

TEST_P(GpuConv, MatchesCpuTwin) {
  const ConvCase c = GetParam();
  SCOPED_TRACE(caseName(c));
  const std::uint32_t seed = static_cast<std::uint32_t>(c.cin * 131 + c.cout * 17 + c.kernel * 3 +
                                                        c.stride + c.width * 7);
  k::Tensor in(c.cin, c.height, c.width);
  fillUniform(in.data, seed, -1, 1);
  const auto w = randomWeights(c.kernel, c.cin, c.cout, seed + 10);
  const int oh = k::convOutputSize(c.height, c.kernel, c.stride);
  const int ow = k::convOutputSize(c.width, c.kernel, c.stride);
  k::Tensor res;
  const bool with_res = c.epilogue == k::Epilogue::ResidualElu;
  if (with_res) {
    res = k::Tensor(c.cout, oh, ow);
    fillUniform(res.data, seed + 20, -1, 1);
  }
  const k::Tensor expect = k::conv2d(in, w, c.stride, c.epilogue, with_res ? &res : nullptr);

  // Input: channels [in_extra_before, +cin) of a larger tensor (extra channels random).
  const int in_total = c.in_extra_before + c.cin;
  std::vector<float> in_big(static_cast<std::size_t>(in_total) * in.plane());
  fillUniform(in_big, seed + 30, -9, 9);
  std::copy(in.data.begin(), in.data.end(), in_big.begin() + static_cast<long>(c.in_extra_before * in.plane()));
  const int out_total = c.out_extra_before + c.cout + c.out_extra_after;
  const std::size_t out_plane = static_cast<std::size_t>(oh) * ow;

  const auto layer = gpu::uploadConvLayer(*alloc_, w, c.stride, c.epilogue);
  const auto in_buf = upload(in_big);
  const auto out_buf = poisoned(static_cast<std::size_t>(out_total) * out_plane);
  gpu::TensorSlice in_s{in_buf, static_cast<std::uint32_t>(in_total), static_cast<std::uint32_t>(c.height),
                        static_cast<std::uint32_t>(c.width), static_cast<std::uint32_t>(c.in_extra_before),
                        static_cast<std::uint32_t>(c.cin)};
  gpu::TensorSlice out_s{out_buf, static_cast<std::uint32_t>(out_total), static_cast<std::uint32_t>(oh),
                         static_cast<std::uint32_t>(ow), static_cast<std::uint32_t>(c.out_extra_before),
                         static_cast<std::uint32_t>(c.cout)};
  gpu::TensorSlice res_s;
  if (with_res) {  // channels [res_extra_before, +cout) of a larger tensor (extra channels random)
    std::vector<float> res_big(static_cast<std::size_t>(c.res_extra_before + c.cout) * res.plane());
    fillUniform(res_big, seed + 40, -9, 9);
    std::copy(res.data.begin(), res.data.end(),
              res_big.begin() + static_cast<long>(c.res_extra_before * res.plane()));
    res_s = gpu::TensorSlice{upload(res_big), static_cast<std::uint32_t>(c.res_extra_before + c.cout),
                             static_cast<std::uint32_t>(oh), static_cast<std::uint32_t>(ow),
                             static_cast<std::uint32_t>(c.res_extra_before),
                             static_cast<std::uint32_t>(c.cout)};
  }

  // Runs `l` on a freshly poisoned output: its channels equal the twin's, the others untouched.
  // Returns the dispatches recorded.
  const auto runAndCheck = [&](const gpu::ConvLayer& l, const gpu::WinogradScratch* scratch) {
    alloc_->upload(out_buf, std::vector<float>(static_cast<std::size_t>(out_total) * out_plane, poison()));
    gpu::CommandSequence seq(*ctx_);
    seq.begin();
    ops_->conv2d(seq, l, in_s, out_s, with_res ? &res_s : nullptr, "conv", scratch);
    seq.end();
    seq.submit();
    const auto got = alloc_->downloadFloats(out_buf);
    const float* written = got.data() + static_cast<std::size_t>(c.out_extra_before) * out_plane;
    const double err = relL2(written, expect.data.data(), expect.size());
    EXPECT_TRUE(err <= 1e-5) << "relative L2 error against the direct twin " << err;
    std::size_t untouched = 0, outside = 0;
    for (std::size_t i = 0; i < static_cast<std::size_t>(out_total) * out_plane; ++i) {
      const auto ch = static_cast<int>(i / out_plane);
      if (ch >= c.out_extra_before && ch < c.out_extra_before + c.cout) continue;
      ++outside;
      untouched += isPoison(got[i]);
    }
    EXPECT_EQ(untouched, outside) << "bytes outside the written channel range changed";
    return seq.dispatchCount();
  };

  // Both workgroup orders of conv2d.comp.
  for (const auto order : {gpu::ConvDispatchOrder::PixelGroupsInner, gpu::ConvDispatchOrder::BlocksInner}) {
    SCOPED_TRACE(order == gpu::ConvDispatchOrder::BlocksInner ? "output blocks inner" : "pixel groups inner");
    ops_->setConvDispatchOrder(order);
    EXPECT_EQ(runAndCheck(layer, nullptr), 1u);
  }
  if (!k::winogradApplies(c.kernel, c.stride)) return;

  // Winograd F(2x2, 3x3): the same output, and each of its three passes equal to its twin
  // (scratch and output poisoned, so an element a pass leaves unwritten fails).
  SCOPED_TRACE("winograd");
  const auto wl = gpu::uploadConvLayer(*alloc_, w, 1, c.epilogue, gpu::MemoryKind::DeviceLocal,
                                       gpu::ConvAlgorithm::Winograd);
  const auto v_floats = gpu::winogradScratchFloats(static_cast<std::uint32_t>(c.cin),
                                                   static_cast<std::uint32_t>(oh), static_cast<std::uint32_t>(ow));
  const auto m_floats = gpu::winogradScratchFloats(static_cast<std::uint32_t>(c.cout),
                                                   static_cast<std::uint32_t>(oh), static_cast<std::uint32_t>(ow));
  // Scratch larger than this layer needs, as in the network (shared by all layers).
  const gpu::WinogradScratch scratch{poisoned(v_floats + 100), poisoned(m_floats + 100)};
  const k::Tensor V = k::winogradInputTransform(in);
  const k::Tensor M = k::winogradBatchedProduct(V, k::winogradFilterTransform(w), c.cin, c.cout);
  for (const auto order : {gpu::ConvDispatchOrder::Auto, gpu::ConvDispatchOrder::PixelGroupsInner,
                           gpu::ConvDispatchOrder::BlocksInner}) {  // of the products pass
    SCOPED_TRACE(order == gpu::ConvDispatchOrder::Auto ? "auto order" : "forced order");
    ops_->setConvDispatchOrder(order);
    for (const auto& b : {scratch.transformed_input, scratch.products})
      alloc_->upload(b, std::vector<float>(b.floats(), poison()));
    EXPECT_EQ(runAndCheck(wl, &scratch), 3u);
    const auto got_v = alloc_->downloadFloats(scratch.transformed_input);
    const auto got_m = alloc_->downloadFloats(scratch.products);
    EXPECT_LE(relL2(got_v.data(), V.data.data(), V.size()), 1e-6) << "input transform";
    EXPECT_LE(relL2(got_m.data(), M.data.data(), M.size()), 1e-5) << "batched products";
  }
}

using E = k::Epilogue;
INSTANTIATE_TEST_SUITE_P(
    Shapes, GpuConv,
    ::testing::Values(
        // cin, cout, width, height, kernel, stride, epilogue, out extra before/after, in extra
        ConvCase{3, 5, 7, 5, 7, 2, E::Elu},
        ConvCase{3, 17, 33, 17, 7, 1, E::None},
        ConvCase{5, 17, 13, 9, 3, 1, E::None},
        ConvCase{17, 64, 33, 17, 3, 2, E::Elu},
        ConvCase{64, 17, 13, 9, 1, 1, E::ResidualElu},
        ConvCase{17, 3, 7, 5, 1, 2, E::None},
        ConvCase{5, 2, 33, 17, 3, 1, E::Sigmoid03},
        ConvCase{64, 64, 16, 8, 3, 1, E::ResidualElu},
        ConvCase{64, 5, 13, 9, 3, 2, E::ResidualElu},
        ConvCase{17, 9, 7, 5, 7, 2, E::Sigmoid03},
        ConvCase{8, 8, 1, 1, 3, 1, E::Elu},
        ConvCase{8, 8, 2, 3, 7, 2, E::None},
        // free concatenation: output written into channels of a larger tensor
        ConvCase{5, 17, 13, 9, 3, 1, E::Elu, 4, 7},
        ConvCase{17, 2, 33, 17, 3, 1, E::Sigmoid03, 64, 3},
        ConvCase{5, 3, 7, 5, 1, 2, E::ResidualElu, 1, 0},
        // input read from a channel slice
        ConvCase{5, 9, 13, 9, 3, 2, E::Elu, 0, 0, 3},
        ConvCase{7, 9, 11, 7, 3, 1, E::ResidualElu, 2, 1, 3, 4},
        ConvCase{40, 33, 9, 6, 3, 1, E::ResidualElu, 0, 0, 0, 7},
        ConvCase{3, 8, 2, 1, 3, 1, E::None, 0, 0, 1},
        // 1x1 stride 1 over rows of whole texels: the input read as vec4
        ConvCase{24, 17, 12, 5, 1, 1, E::ResidualElu, 3, 2, 5, 3},
        ConvCase{8, 8, 4, 1, 1, 1, E::None}),
    [](const ::testing::TestParamInfo<ConvCase>& i) { return "case" + std::to_string(i.index); });

struct SpatialCase {
  int channels, width, height;
  int out_extra_before = 0, out_extra_after = 0, in_extra_before = 0;
};

enum class SpatialOp { MaxPool, Upsample };

// Returns the chunks the dispatch was split into (0: its grid fitted the device's counts).
std::size_t runSpatialCase(GpuTest& t, gpu::BufferAllocator& alloc, gpu::Operations& ops,
                           gpu::Context& ctx, SpatialOp op, const SpatialCase& c) {
  const std::string what = std::string(op == SpatialOp::MaxPool ? "maxpool " : "upsample ") +
                           std::to_string(c.channels) + " " + std::to_string(c.width) + "x" +
                           std::to_string(c.height) + " out+" + std::to_string(c.out_extra_before) +
                           "/" + std::to_string(c.out_extra_after) + " in+" +
                           std::to_string(c.in_extra_before);
  SCOPED_TRACE(what);
  (void)t;
  k::Tensor in(c.channels, c.height, c.width);
  // Mostly negative, as after an ELU: the zero padding of the max-pool must show.
  fillUniform(in.data, static_cast<std::uint32_t>(c.channels * 31 + c.width), -1.0f, 0.3f);
  const k::Tensor expect = op == SpatialOp::MaxPool ? k::maxpool3x3s2(in) : k::upsampleNearest2x(in);
  const int in_total = c.in_extra_before + c.channels;
  std::vector<float> in_big(static_cast<std::size_t>(in_total) * in.plane(), 5.0f);
  std::copy(in.data.begin(), in.data.end(), in_big.begin() + static_cast<long>(c.in_extra_before * in.plane()));
  const int out_total = c.out_extra_before + c.channels + c.out_extra_after;
  const std::size_t out_plane = expect.plane();

  auto in_buf = alloc.allocateFloats(in_big.size());
  alloc.upload(in_buf, in_big);
  auto out_buf = alloc.allocateFloats(static_cast<std::size_t>(out_total) * out_plane);
  alloc.upload(out_buf, std::vector<float>(static_cast<std::size_t>(out_total) * out_plane, poison()));
  const gpu::TensorSlice in_s{in_buf, static_cast<std::uint32_t>(in_total),
                              static_cast<std::uint32_t>(c.height), static_cast<std::uint32_t>(c.width),
                              static_cast<std::uint32_t>(c.in_extra_before),
                              static_cast<std::uint32_t>(c.channels)};
  const gpu::TensorSlice out_s{out_buf, static_cast<std::uint32_t>(out_total),
                               static_cast<std::uint32_t>(expect.height),
                               static_cast<std::uint32_t>(expect.width),
                               static_cast<std::uint32_t>(c.out_extra_before),
                               static_cast<std::uint32_t>(c.channels)};
  gpu::CommandSequence seq(ctx);
  seq.begin();
  if (op == SpatialOp::MaxPool) ops.maxpool3x3s2(seq, in_s, out_s, "pool");
  else ops.upsampleNearest2x(seq, in_s, out_s, "up");
  seq.end();
  seq.submit();
  const auto got = alloc.downloadFloats(out_buf);
  const double err =
      relL2(got.data() + static_cast<std::size_t>(c.out_extra_before) * out_plane, expect.data.data(),
            expect.size());
  EXPECT_TRUE(err <= 1e-5) << "relative L2 error " << err;
  std::size_t changed = 0;
  for (std::size_t i = 0; i < static_cast<std::size_t>(out_total) * out_plane; ++i) {
    const auto ch = static_cast<int>(i / out_plane);
    if (ch < c.out_extra_before || ch >= c.out_extra_before + c.channels) changed += !isPoison(got[i]);
  }
  EXPECT_EQ(changed, 0u) << "bytes outside the written channel range changed";
  return seq.splitChunkCount();
}

const SpatialCase kSpatialCases[] = {
    {3, 7, 5}, {17, 13, 9}, {64, 33, 17}, {5, 1, 1}, {2, 2, 2}, {64, 16, 8},
    {5, 13, 9, 3, 4}, {2, 33, 17, 64, 0}, {3, 7, 5, 0, 2, 2}};

TEST_F(GpuTest, MaxPoolMatchesCpuTwin) {
  for (const auto& c : kSpatialCases) runSpatialCase(*this, *alloc_, *ops_, *ctx_, SpatialOp::MaxPool, c);
}

TEST_F(GpuTest, UpsampleMatchesCpuTwin) {
  for (const auto& c : kSpatialCases) runSpatialCase(*this, *alloc_, *ops_, *ctx_, SpatialOp::Upsample, c);
}

// A grid beyond the device's workgroup counts (65535 per axis on lavapipe) is recorded in
// chunks, and every element of the last chunk is written: on x, the pixel groups of one plane
// of 4096 x N pixels; on y, the channels (one per workgroup row) of a 1x1 tensor.
TEST_F(GpuTest, GridsBeyondTheDevicesWorkgroupCountsAreSplitAndFullyWritten) {
  const auto& lim = ctx_->limits().maxComputeWorkGroupCount;
  const std::uint64_t local = ops_->localSize();
  const std::uint64_t rows = (std::uint64_t(lim[0]) + 1) * local / 4096 + 1;
  const std::uint64_t out_bytes = 4 * 4096 * rows * 4;  // the upsampled plane, floats
  if (rows > 4096 || out_bytes > ctx_->limits().maxStorageBufferRange)
    GTEST_SKIP() << "a grid over " << lim[0] << " workgroups needs a larger buffer than this device binds";
  const SpatialCase wide{1, 4096, static_cast<int>(rows)};
  EXPECT_GE(runSpatialCase(*this, *alloc_, *ops_, *ctx_, SpatialOp::Upsample, wide), 2u);
  if (lim[1] < (1u << 20)) {
    const SpatialCase deep{static_cast<int>(lim[1]) + 3, 1, 1};
    EXPECT_GE(runSpatialCase(*this, *alloc_, *ops_, *ctx_, SpatialOp::MaxPool, deep), 2u);
  }
}

// ---------------------------------------------------------------- input preparation

struct PrepCase {
  int width, height, out_w, out_h;
  k::PixelOrder order;
  k::ResizeFilter filter;
  int row_padding = 0;  // extra bytes per row (a stride longer than the row)
  int out_c_offset = 0, out_c_total = 3;
};

TEST_F(GpuTest, InputPreparationMatchesCpuTwin) {
  using O = k::PixelOrder;
  using F = k::ResizeFilter;
  const PrepCase cases[] = {
      {1241, 376, 512, 256, O::Bgr, F::Bilinear}, {1241, 376, 512, 256, O::Bgr, F::Area},
      {301, 97, 128, 64, O::Grey, F::Area, 3},    {301, 97, 128, 64, O::Rgb, F::Bilinear, 1},
      {50, 30, 128, 64, O::Bgr, F::Area, 0, 2, 7}, {64, 64, 64, 64, O::Grey, F::Bilinear},
      {13, 7, 5, 3, O::Rgb, F::Area, 2, 1, 4},
      // more than one workgroup of 64 and a last one partly filled (91 and 189 pixels)
      {40, 30, 13, 7, O::Bgr, F::Bilinear},     {100, 50, 21, 9, O::Grey, F::Area}};
  for (const PrepCase& c : cases) {
    SCOPED_TRACE(std::to_string(c.width) + "x" + std::to_string(c.height) + " -> " +
                 std::to_string(c.out_w) + "x" + std::to_string(c.out_h) + " order " +
                 std::to_string(int(c.order)) + " filter " + std::to_string(int(c.filter)));
    const int channels = c.order == O::Grey ? 1 : 3;
    const std::size_t stride = std::size_t(c.width) * channels + std::size_t(c.row_padding);
    std::vector<std::uint8_t> bytes(stride * c.height);
    std::uint32_t state = 12345u + std::uint32_t(c.width);
    for (auto& b : bytes) b = std::uint8_t((state = state * 1664525u + 1013904223u) >> 24);
    const k::ImageU8View image{bytes.data(), c.width, c.height, stride, c.order};
    k::Tensor expect(c.out_c_total, c.out_h, c.out_w, poison());
    k::prepareInput(image, c.filter, expect, c.out_c_offset);

    auto src = alloc_->allocate(bytes.size(), gpu::MemoryKind::HostVisible);
    alloc_->upload(src, bytes.data(), bytes.size());
    auto out_buf = alloc_->allocateFloats(expect.size());
    alloc_->upload(out_buf, std::vector<float>(expect.size(), poison()));
    const gpu::TensorSlice out{out_buf, std::uint32_t(c.out_c_total), std::uint32_t(c.out_h),
                               std::uint32_t(c.out_w), std::uint32_t(c.out_c_offset), 3};
    gpu::CommandSequence seq(*ctx_);
    seq.begin();
    ops_->prepareInput(seq, src, c.width, c.height, stride, c.order, c.filter, out, "prep");
    seq.end();
    seq.submit();
    const auto got = alloc_->downloadFloats(out_buf);
    const std::size_t plane = expect.plane(), first = std::size_t(c.out_c_offset) * plane;
    EXPECT_LE(relL2(got.data() + first, expect.data.data() + first, 3 * plane), 1e-5);
    std::size_t outside_written = 0;
    ASSERT_GE(got.size(), expect.size());  // (the allocator rounds sizes up to 16 bytes)
    for (std::size_t i = 0; i < expect.size(); ++i)
      if (i < first || i >= first + 3 * plane) outside_written += !isPoison(got[i]);
    EXPECT_EQ(outside_written, 0u) << "channels outside the slice were written";
  }
}

TEST_F(GpuTest, InputPreparationRejectsShortBuffersAndHugeShrinks) {
  auto src = alloc_->allocate(64, gpu::MemoryKind::HostVisible);
  auto out_buf = alloc_->allocateFloats(3 * 4 * 4);
  const auto out = gpu::TensorSlice::whole(out_buf, 3, 4, 4);
  gpu::CommandSequence seq(*ctx_);
  seq.begin();
  EXPECT_THROW(ops_->prepareInput(seq, src, 10, 10, 30, k::PixelOrder::Rgb,
                                  k::ResizeFilter::Bilinear, out, "short"),
               std::invalid_argument);
  auto big = alloc_->allocate(300 * 300, gpu::MemoryKind::HostVisible);
  EXPECT_THROW(ops_->prepareInput(seq, big, 300, 300, 300, k::PixelOrder::Grey,
                                  k::ResizeFilter::Area, out, "75x shrink"),
               std::invalid_argument);
  seq.end();
}

// ---------------------------------------------------------------- command sequences

// conv(7x7/2, elu) -> maxpool -> conv(3x3) into a concat buffer whose other part is the
// upsampled pool output -> conv: read-after-write chains in one command buffer.
TEST_F(GpuTest, ChainedDispatchesWithBarriersMatchTwinsAndAreTimed) {
  k::Tensor x(3, 17, 33);
  fillUniform(x.data, 99, 0, 1);
  const auto w1 = randomWeights(7, 3, 16, 1), w2 = randomWeights(3, 16, 8, 2),
             w3 = randomWeights(3, 24, 5, 3);
  // twins
  const auto c1 = k::conv2d(x, w1, 2, E::Elu);                // 16 x 9 x 17
  const auto p1 = k::maxpool3x3s2(c1);                        // 16 x 5 x 9
  k::Tensor cat(24, 10, 18);                                  // [conv2(up(p1)) 8, up(p1) 16]
  const auto up = k::upsampleNearest2x(p1);
  k::upsampleNearest2x(p1, cat, 8);
  k::conv2d(up, w2, 1, E::Elu, nullptr, cat, 0);
  const auto expect = k::conv2d(cat, w3, 1, E::Sigmoid03);

  auto U = [](int v) { return static_cast<std::uint32_t>(v); };
  const auto L1 = gpu::uploadConvLayer(*alloc_, w1, 2, E::Elu);
  const auto L2 = gpu::uploadConvLayer(*alloc_, w2, 1, E::Elu);
  const auto L3 = gpu::uploadConvLayer(*alloc_, w3, 1, E::Sigmoid03);
  const auto bx = upload(x.data);
  const auto b1 = poisoned(c1.size()), bp = poisoned(p1.size()), bu = poisoned(up.size()),
             bc = poisoned(cat.size()), bo = poisoned(expect.size());
  const auto sx = gpu::TensorSlice::whole(bx, 3, 17, 33);
  const auto s1 = gpu::TensorSlice::whole(b1, 16, U(c1.height), U(c1.width));
  const auto sp = gpu::TensorSlice::whole(bp, 16, U(p1.height), U(p1.width));
  const auto su = gpu::TensorSlice::whole(bu, 16, 10, 18);
  const gpu::TensorSlice cat_a{bc, 24, 10, 18, 0, 8}, cat_b{bc, 24, 10, 18, 8, 16};
  const auto scat = gpu::TensorSlice::whole(bc, 24, 10, 18);
  const auto so = gpu::TensorSlice::whole(bo, 5, 10, 18);

  gpu::CommandSequence seq(*ctx_);
  seq.begin();
  ops_->conv2d(seq, L1, sx, s1, nullptr, "conv1");
  ops_->maxpool3x3s2(seq, s1, sp, "pool1");
  ops_->upsampleNearest2x(seq, sp, cat_b, "up_into_concat");  // independent of the next one
  ops_->upsampleNearest2x(seq, sp, su, "up");
  ops_->conv2d(seq, L2, su, cat_a, nullptr, "conv2_into_concat");
  ops_->conv2d(seq, L3, scat, so, nullptr, "conv3");
  seq.end();
  EXPECT_EQ(seq.dispatchCount(), 6u);
  EXPECT_GE(seq.barrierCount(), 4u);
  EXPECT_LT(seq.barrierCount(), 6u) << "two independent upsamplings need no barrier between them";
  for (int run = 0; run < 2; ++run) {  // a recorded sequence can be resubmitted
    for (const auto& b : {b1, bp, bu, bc, bo})  // every result is this run's
      alloc_->upload(b, std::vector<float>(b.floats(), poison()));
    seq.submit();
    const auto got = alloc_->downloadFloats(bo);
    const double err = relL2(got.data(), expect.data.data(), expect.size());
    EXPECT_TRUE(err <= 1e-5) << "run " << run << " relative L2 error " << err;
    if (seq.timestampsSupported()) {
      ASSERT_EQ(seq.timings().size(), 6u);
      EXPECT_EQ(seq.timings()[0].name, "conv1");
      EXPECT_EQ(seq.timings()[5].name, "conv3");
      for (const auto& t : seq.timings()) EXPECT_TRUE(t.ms >= 0.0 && t.ms < 60'000.0) << t.name;
      EXPECT_GT(seq.totalMs(), 0.0);
    }
  }
  if (!seq.timestampsSupported()) std::cout << "  (timestamps unsupported on this queue)\n";
}

// A reads P and writes Q; B writes P (a write after A's read: an execution barrier); C reads Q.
// The barrier before B is the last one before C, so it must also make A's write of Q visible.
TEST_F(GpuTest, ABarrierForAWriteAfterReadAlsoMakesTheEarlierWritesVisible) {
  k::Tensor p0(3, 4, 6), r(3, 2, 3);
  fillUniform(p0.data, 11, -1, 1);
  fillUniform(r.data, 12, -1, 1);
  const auto expect_s = k::upsampleNearest2x(k::upsampleNearest2x(p0));
  const auto expect_p = k::upsampleNearest2x(r);
  const auto bp = upload(p0.data), br = upload(r.data);
  const auto bq = poisoned(3 * 8 * 12), bs = poisoned(expect_s.size());
  const auto sp = gpu::TensorSlice::whole(bp, 3, 4, 6), sr = gpu::TensorSlice::whole(br, 3, 2, 3);
  const auto sq = gpu::TensorSlice::whole(bq, 3, 8, 12), ss = gpu::TensorSlice::whole(bs, 3, 16, 24);
  gpu::CommandSequence seq(*ctx_);
  seq.begin();
  ops_->upsampleNearest2x(seq, sp, sq, "A: P -> Q");
  ops_->upsampleNearest2x(seq, sr, sp, "B: R -> P");
  ops_->upsampleNearest2x(seq, sq, ss, "C: Q -> S");
  seq.end();
  EXPECT_EQ(seq.barrierCount(), 1u) << "B waits for A's read; C's input was covered by that barrier";
  EXPECT_EQ(seq.bufferBarrierCount(), 1u) << "A's write of Q made visible to C";
  seq.submit();
  EXPECT_EQ(alloc_->downloadFloats(bs), expect_s.data) << "C read Q as A wrote it";
  EXPECT_EQ(alloc_->downloadFloats(bp), expect_p.data) << "B wrote P after A read it";
}

TEST_F(GpuTest, StagedBuffersFeedShaders) {
  // map_device_local = false: device-local buffers are reached only through staging copies.
  gpu::AllocatorOptions o;
  o.map_device_local = false;
  gpu::BufferAllocator staged(*ctx_, o);
  k::Tensor x(5, 9, 13);
  fillUniform(x.data, 5, -1, 1);
  const auto w = randomWeights(3, 5, 9, 6);
  const auto expect = k::conv2d(x, w, 1, E::Elu);
  const auto L = gpu::uploadConvLayer(staged, w, 1, E::Elu);
  const auto bx = staged.allocateFloats(x.size());
  staged.upload(bx, x.data);
  const auto bo = staged.allocateFloats(expect.size());
  staged.upload(bo, std::vector<float>(expect.size(), poison()));
  if (bo.mapped) GTEST_SKIP() << "allocator mapped a device-local buffer despite the option";
  gpu::CommandSequence seq(*ctx_);
  seq.begin();
  ops_->conv2d(seq, L, gpu::TensorSlice::whole(bx, 5, 9, 13), gpu::TensorSlice::whole(bo, 9, 9, 13),
               nullptr, "conv");
  seq.end();
  seq.submit();
  const auto got = staged.downloadFloats(bo);
  const double err = relL2(got.data(), expect.data.data(), expect.size());
  EXPECT_TRUE(err <= 1e-5) << err;
}

TEST_F(GpuTest, ShapeMismatchesAreRejectedBeforeRecording) {
  const auto w = randomWeights(3, 4, 8, 1);
  const auto L = gpu::uploadConvLayer(*alloc_, w, 2, E::None);
  const auto b = alloc_->allocateFloats(4 * 9 * 9);
  const auto o = alloc_->allocateFloats(8 * 5 * 5);
  const auto o9 = alloc_->allocateFloats(8 * 9 * 9);
  gpu::CommandSequence seq(*ctx_);
  seq.begin();
  const auto in = gpu::TensorSlice::whole(b, 4, 9, 9);
  const auto out = gpu::TensorSlice::whole(o, 8, 5, 5);
  // Each call has exactly one thing wrong, and the refusal names it.
  const auto refused = [&](const gpu::TensorSlice& i, const gpu::TensorSlice& u,
                           const gpu::TensorSlice* r, const std::string& reason) {
    try {
      ops_->conv2d(seq, L, i, u, r, "x");
      ADD_FAILURE() << "accepted; expected a refusal for: " << reason;
    } catch (const std::invalid_argument& e) {
      EXPECT_NE(std::string(e.what()).find(reason), std::string::npos) << e.what();
    }
  };
  refused(in, gpu::TensorSlice::whole(o9, 8, 9, 9), nullptr, "expected 8 channels of 5x5");
  refused(gpu::TensorSlice::whole(b, 3, 9, 9), out, nullptr, "the layer expects 4 channels");
  const auto res = gpu::TensorSlice::whole(o9, 8, 5, 5);  // the output's shape
  refused(in, out, &res, "a residual is given exactly with the residual+elu epilogue");
  // 4 of 40 channels: the layer's cin, but the buffer holds only 4 x 9 x 9 floats
  refused(gpu::TensorSlice{b, 40, 9, 9, 0, 4}, out, nullptr, "input buffer has");
  ops_->conv2d(seq, L, in, out, nullptr, "x");  // and the right call is recorded
  EXPECT_EQ(seq.dispatchCount(), 1u);
  seq.begin();  // discard
  EXPECT_THROW(gpu::uploadConvLayer(*alloc_, randomWeights(5, 4, 8, 1), 1, E::None),
               std::invalid_argument);  // kernel 5 unsupported
  for (const auto& [kernel, stride] : {std::pair{3, 2}, std::pair{1, 1}, std::pair{7, 1}})
    EXPECT_THROW(gpu::uploadConvLayer(*alloc_, randomWeights(kernel, 4, 8, 1), stride, E::None,
                                      gpu::MemoryKind::DeviceLocal, gpu::ConvAlgorithm::Winograd),
                 std::invalid_argument)
        << "Winograd F(2x2, 3x3) for a " << kernel << "x" << kernel << " stride-" << stride;
  const auto W = gpu::uploadConvLayer(*alloc_, randomWeights(3, 4, 8, 1), 1, E::None,
                                      gpu::MemoryKind::DeviceLocal, gpu::ConvAlgorithm::Winograd);
  const auto out9 = gpu::TensorSlice::whole(alloc_->allocateFloats(8 * 9 * 9), 8, 9, 9);
  const gpu::WinogradScratch enough{alloc_->allocateFloats(gpu::winogradScratchFloats(4, 9, 9)),
                                    alloc_->allocateFloats(gpu::winogradScratchFloats(8, 9, 9))};
  ops_->conv2d(seq, W, in, out9, nullptr, "x", &enough);  // the shapes themselves are right
  EXPECT_EQ(seq.dispatchCount(), 3u);
  seq.begin();  // discard
  EXPECT_THROW(ops_->conv2d(seq, W, in, out9, nullptr, "x"), std::invalid_argument)
      << "a Winograd layer without scratch";
  EXPECT_EQ(gpu::winogradScratchFloats(4, 9, 9), 16u * 4 * 28) << "25 tiles, 28 columns";
  const gpu::WinogradScratch small{alloc_->allocateFloats(16 * 4 * 25),
                                   alloc_->allocateFloats(gpu::winogradScratchFloats(8, 9, 9))};
  EXPECT_THROW(ops_->conv2d(seq, W, in, out9, nullptr, "x", &small), std::invalid_argument)
      << "scratch without the padding columns";
  EXPECT_EQ(seq.dispatchCount(), 0u);
  seq.end();
}

TEST_F(GpuTest, StorageBuffersPastTheDevicesRangeAreRefused) {
  // A binding's range is checked against maxStorageBufferRange before Vulkan sees it (a driver
  // that enforces the limit would otherwise read or write past what the shader can address).
  gpu::PipelineCache cache(*ctx_);
  const auto& pipe = cache.get(gpu::PipelineDesc{"maxpool", 2, 32, {64}});
  const auto in = alloc_->allocateFloats(4 * 4), out = alloc_->allocateFloats(4);
  gpu::Buffer huge = out;  // never dereferenced: the check comes first
  huge.size = VkDeviceSize(ctx_->limits().maxStorageBufferRange) + 16;
  const std::array<std::int32_t, 8> push{4, 4, 1, 0, 2, 2, 0, 1};
  const std::array<gpu::Binding, 2> too_big{gpu::Binding{in, gpu::Access::Read},
                                            gpu::Binding{huge, gpu::Access::Write}};
  const std::array<gpu::Binding, 2> right{gpu::Binding{in, gpu::Access::Read},
                                          gpu::Binding{out, gpu::Access::Write}};
  gpu::CommandSequence seq(*ctx_);
  seq.begin();
  EXPECT_THROW(seq.dispatch(pipe, too_big, push.data(), sizeof(push), 1, 1, 1, "x"),
               std::invalid_argument);
  EXPECT_NO_THROW(seq.dispatch(pipe, right, push.data(), sizeof(push), 1, 1, 1, "x"));
  seq.end();
  // Winograd's transformed input is about 4x the layer's input: the network's layers at
  // 512x256 fit, a 98-channel layer at 2560x1280 (819,200 tiles) is past the limits.
  EXPECT_TRUE(gpu::winogradFits(*ctx_, 98, 32, 128, 256));
  EXPECT_TRUE(gpu::winogradFits(*ctx_, 2048, 512, 8, 16));
  const std::size_t v_bytes = gpu::winogradScratchFloats(98, 1280, 2560) * sizeof(float);
  EXPECT_GT(v_bytes, VkDeviceSize(1) << 32) << "past any 32-bit range";
  EXPECT_FALSE(gpu::winogradFits(*ctx_, 98, 32, 1280, 2560));
}

TEST_F(GpuTest, BindingsMustMatchThePipelinesDescriptorKinds) {
  // conv2d.comp reads bindings 0 and 1 as texel buffers: a storage buffer there, a texel view
  // elsewhere, or a writable texel buffer is refused when recording, before Vulkan sees it.
  gpu::PipelineCache cache(*ctx_);
  const auto& pipe = cache.get(gpu::PipelineDesc{"conv2d", 5, 52, {64, 3, 1, 0}, 0b11});
  const auto b = alloc_->allocateFloats(64);
  const std::array<std::int32_t, 13> push{};
  using gpu::Access, gpu::Binding, gpu::TexelFormat;
  const Binding tex{b, Access::Read, TexelFormat::R32Float}, buf{b, Access::Read};
  const std::array<Binding, 5> storage_at_0{buf, tex, buf, Binding{b, Access::Write}, buf};
  const std::array<Binding, 5> texel_at_2{tex, tex, tex, Binding{b, Access::Write}, buf};
  const std::array<Binding, 5> writable_texel{Binding{b, Access::ReadWrite, TexelFormat::R32Float},
                                              tex, buf, Binding{b, Access::Write}, buf};
  const Binding rgba{b, Access::Read, TexelFormat::Rgba32Float};
  const std::array<Binding, 5> right{tex, rgba, buf, Binding{b, Access::Write}, buf};
  gpu::CommandSequence seq(*ctx_);
  seq.begin();
  for (const auto* set : {&storage_at_0, &texel_at_2, &writable_texel})
    EXPECT_THROW(seq.dispatch(pipe, *set, push.data(), sizeof(push), 1, 1, 1, "x"),
                 std::invalid_argument);
  EXPECT_EQ(seq.dispatchCount(), 0u);
  // The same call with the right kinds is accepted: the refusals above are the bindings'.
  EXPECT_NO_THROW(seq.dispatch(pipe, right, push.data(), sizeof(push), 1, 1, 1, "x"));
  EXPECT_EQ(seq.dispatchCount(), 1u);
  seq.end();
}

// ---------------------------------------------------------------- measurement (not a test)

// Run with: test_gpu --gtest_also_run_disabled_tests --gtest_filter='*DISABLED_Conv3x3*'
// Times one 3x3 stride-1 layer both ways (direct, Winograd with its three passes apart).
void timeConv3x3(int C, int W, int H) {
  std::unique_ptr<gpu::Context> ctx;
  try {
    ctx = std::make_unique<gpu::Context>(gpu::ContextOptions{});
  } catch (const gpu::NoDeviceError& e) {
    GTEST_SKIP() << e.what();
  }
  gpu::BufferAllocator alloc(*ctx);
  gpu::Operations ops(*ctx);
  const int runs = 5;
  k::Tensor x(C, H, W);
  fillUniform(x.data, 1, -1, 1);
  const auto w = randomWeights(3, C, C, 2);
  const auto bx = alloc.allocateFloats(x.size());
  alloc.upload(bx, x.data);
  const auto bo = alloc.allocateFloats(x.size());
  const auto scratch_floats = gpu::winogradScratchFloats(std::uint32_t(C), std::uint32_t(H), std::uint32_t(W));
  const gpu::WinogradScratch scratch{alloc.allocateFloats(scratch_floats), alloc.allocateFloats(scratch_floats)};
  const auto expect = k::conv2d(x, w, 1, E::Elu);
  const double flop = 2.0 * H * W * 9.0 * C * C;
  for (const auto algorithm : {gpu::ConvAlgorithm::Direct, gpu::ConvAlgorithm::Winograd}) {
    const auto L = gpu::uploadConvLayer(alloc, w, 1, E::Elu, gpu::MemoryKind::DeviceLocal, algorithm);
    gpu::CommandSequence seq(*ctx);
    seq.begin();
    ops.conv2d(seq, L, gpu::TensorSlice::whole(bx, std::uint32_t(C), std::uint32_t(H), std::uint32_t(W)),
               gpu::TensorSlice::whole(bo, std::uint32_t(C), std::uint32_t(H), std::uint32_t(W)), nullptr,
               "conv3x3", &scratch);
    seq.end();
    seq.submit();  // warm-up
    std::vector<std::vector<double>> pass_ms(seq.dispatchCount());
    std::vector<double> total_ms;
    for (int r = 0; r < runs; ++r) {
      seq.submit();
      if (!seq.timestampsSupported()) GTEST_SKIP() << "no timestamps";
      for (size_t i = 0; i < seq.timings().size(); ++i) pass_ms[i].push_back(seq.timings()[i].ms);
      total_ms.push_back(seq.totalMs());
    }
    for (auto& v : pass_ms) std::sort(v.begin(), v.end());
    std::sort(total_ms.begin(), total_ms.end());
    const double ms = total_ms[runs / 2];
    std::cout << "conv 3x3 " << C << "->" << C << " at " << W << "x" << H << " on "
              << ctx->deviceInfo().name << ", "
              << (algorithm == gpu::ConvAlgorithm::Winograd ? "winograd" : "direct") << ": median of "
              << runs << " " << ms << " ms, " << flop / (ms * 1e6) << " GFLOP/s (direct count)";
    if (pass_ms.size() == 3)
      std::cout << "; passes " << pass_ms[0][runs / 2] << " / " << pass_ms[1][runs / 2] << " / "
                << pass_ms[2][runs / 2] << " ms";
    std::cout << "\n";
    const auto got = alloc.downloadFloats(bo);
    EXPECT_TRUE(relL2(got.data(), expect.data.data(), expect.size()) <= 1e-5);
  }
}

TEST(GpuBenchmark, DISABLED_Conv3x3_256to256_32x16) { timeConv3x3(256, 32, 16); }
TEST(GpuBenchmark, DISABLED_Conv3x3_64to64_128x64) { timeConv3x3(64, 128, 64); }

}  // namespace
