// The two network executors: the CPU twin (kernels/) walking the monodepth graph, and the
// Vulkan executor (one recorded command sequence) against it on lavapipe with the same random
// weights. The Khronos validation layer is enabled when installed and any message fails a GPU
// test; without a Vulkan device the GPU tests skip, saying why.
#include <gtest/gtest.h>

#include "vulkan_test_context.hpp"

#include <cmath>
#include <cstdint>
#include <filesystem>
#include <limits>
#include <memory>
#include <string>
#include <vector>

#include "cnnsvo/depth/cpu_network.hpp"
#include "cnnsvo/depth/network_plan.hpp"
#include "cnnsvo/depth/twin_comparison.hpp"
#include "cnnsvo/depth/vulkan_network.hpp"
#include "cnnsvo/error.hpp"
#include "cnnsvo/gpu/context.hpp"
#include "kernels/winograd.hpp"
#include "temp_dir.hpp"

using namespace cnnsvo;
using namespace cnnsvo::depth;
namespace fs = std::filesystem;

namespace {

constexpr std::uint32_t kSeed = 2024;

// A smooth, textured RGB image in [0, 1] (3 x h x w planar), different per `phase`.
std::vector<float> testImage(int w, int h, float phase = 0.0f) {
  std::vector<float> rgb(size_t(3) * w * h);
  for (int c = 0; c < 3; ++c)
    for (int y = 0; y < h; ++y)
      for (int x = 0; x < w; ++x)
        rgb[(size_t(c) * h + y) * w + x] =
            0.5f + 0.4f * std::sin(0.11f * float(x) * float(c + 1) + 0.07f * float(y) + phase) *
                       std::cos(0.05f * float(y) - 0.3f * float(c));
  return rgb;
}

// sqrt(sum (a - b)^2 / sum b^2); NaN when any value is NaN (so an unwritten element fails).
double relL2(const std::vector<float>& a, const std::vector<float>& b) {
  if (a.size() != b.size()) return std::numeric_limits<double>::infinity();
  double num = 0, den = 0;
  for (size_t i = 0; i < a.size(); ++i) {
    const double d = double(a[i]) - b[i];
    num += d * d;
    den += double(b[i]) * b[i];
  }
  return std::sqrt(num / den);
}

double rms(const std::vector<float>& v) {
  double s = 0;
  for (float x : v) s += double(x) * x;
  return std::sqrt(s / double(v.size()));
}

bool allFinite(const std::vector<float>& v) {
  for (float x : v)
    if (!std::isfinite(x)) return false;
  return true;
}

class VulkanNetworkTest : public cnnsvo::test::ValidatedVulkanTest {};

// Dispatches of the whole network recorded without input preparation: one per executed op,
// three per Winograd convolution (input transform, products, output transform), which the
// executor uses for the 3x3 stride-1 convolutions with at least 32 output channels.
std::size_t recordedDispatches(const NetworkGraph& g, gpu::ConvAlgorithm conv3x3) {
  std::size_t n = 0, winograd = 0;
  for (const Op* op : executedOps(g)) {
    const bool w = op->kind == OpKind::Conv && conv3x3 == gpu::ConvAlgorithm::Winograd &&
                   kernels::winogradApplies(op->kernel, op->stride) &&
                   g.tensors[size_t(op->output)].channels >= 32;
    n += w ? 3 : 1;
    winograd += w;
  }
  // 28 3x3 stride-1 convolutions, less the 4 disparity heads and the two 16-channel decoder convs
  EXPECT_EQ(winograd, conv3x3 == gpu::ConvAlgorithm::Winograd ? 22u : 0u);
  return n;
}

// The Vulkan executor against the CPU twin (direct convolutions) on one input.
void expectVulkanMatchesCpu(const gpu::Context& ctx, int w, int h, bool all_heads,
                            gpu::ConvAlgorithm conv3x3) {
  const NetworkGraph graph = buildMonodepthResnet50(w, h);
  const NetworkWeights weights = randomWeights(graph, kSeed);
  const std::vector<float> rgb = testImage(w, h);

  CpuDisparityNetwork cpu(graph, weights, "randomWeights");
  const std::vector<float> cpu_disp = cpu.disparity(rgb);

  VulkanDisparityNetwork gpu(ctx, graph, weights, "randomWeights", conv3x3);
  gpu.fillActivations(std::numeric_limits<float>::quiet_NaN());
  const std::vector<float> gpu_disp = gpu.disparity(rgb);

  ASSERT_EQ(gpu_disp.size(), size_t(w) * h);
  const TwinComparison disp1 = compareWithTwin(gpu_disp, cpu_disp);
  EXPECT_TRUE(disp1.passed()) << "disp1 at " << w << "x" << h << ": relative L2 " << disp1.rel_l2
                              << ", " << disp1.non_finite << " not finite";
  for (float d : gpu_disp) {
    ASSERT_GT(d, 0.0f);
    ASSERT_LT(d, 0.3f);
  }
  if (!all_heads) return;
  for (int head : {graph.disp1, graph.disp2, graph.disp3, graph.disp4})
    EXPECT_TRUE(compareWithTwin(gpu.downloadTensor(head), cpu.tensor(head).data).passed())
        << graph.tensor_names[size_t(head)];
  // The tensors that live inside a concatenation (skips, upconvs, udisps) read back from their
  // own channels of it.
  const auto placement = placeTensors(graph);
  int members = 0;
  for (size_t t = 0; t < graph.tensors.size(); ++t) {
    if (placement[t].isStorage(int(t))) continue;
    ++members;
    EXPECT_TRUE(compareWithTwin(gpu.downloadTensor(int(t)), cpu.tensor(int(t)).data).passed())
        << graph.tensor_names[t];
  }
  EXPECT_GT(members, 10);
}

}  // namespace

// ---------------------------------------------------------------- plan (no GPU)

TEST(NetworkPlan, ConcatInputsLiveInTheirConcatAtTheirOffsets) {
  const NetworkGraph g = buildMonodepthResnet50(128, 64);
  const auto placement = placeTensors(g);
  int concats = 0, concat_inputs = 0;
  for (const Op& op : g.ops) {
    if (op.kind != OpKind::Concat) continue;
    ++concats;
    int offset = 0;
    for (int t : op.inputs) {
      EXPECT_EQ(placement[size_t(t)].storage, op.output) << g.tensor_names[size_t(t)];
      EXPECT_EQ(placement[size_t(t)].channel_offset, offset) << g.tensor_names[size_t(t)];
      offset += g.tensors[size_t(t)].channels;
      ++concat_inputs;
    }
    EXPECT_EQ(offset, g.tensors[size_t(op.output)].channels) << op.label << ": slices tile it";
  }
  EXPECT_EQ(concats, 6);
  int storages = 0;
  for (size_t t = 0; t < g.tensors.size(); ++t) storages += placement[t].isStorage(int(t));
  EXPECT_EQ(storages, int(g.tensors.size()) - concat_inputs);
  // The encoder outputs that skip to the decoder are written straight into the concats.
  EXPECT_EQ(placement[size_t(g.disp1)].storage, g.disp1);
  EXPECT_EQ(executedOps(g).size(), 81u + 1u + 9u) << "convs, pool1, 6 upconv + 3 udisp upsamplings";
}

TEST(NetworkPlan, TimingNamesAreTheTensorFlowScopes) {
  const NetworkGraph g = buildMonodepthResnet50(64, 64);
  const auto ops = executedOps(g);
  EXPECT_EQ(timingName(*ops.front()), "model/encoder/Conv");
  EXPECT_EQ(timingName(*ops[1]), "pool1");
  EXPECT_EQ(timingName(*ops.back()), "model/decoder/Conv_15");
  double flops = 0;
  for (const Op* op : ops) flops += opFlops(*op, g);
  EXPECT_DOUBLE_EQ(flops, 2.0 * double(g.multiplyAccumulates()));
}

// ---------------------------------------------------------------- CPU executor

TEST(CpuNetwork, ActivationsStayOfOrderOneWithRandomWeights) {
  // randomWeights promises He scaling that keeps activations of order 1 through 81 layers; a
  // wrong gain (or a wrong graph) makes conv5 explode or vanish and the heads saturate at 0/0.3.
  const NetworkGraph g = buildMonodepthResnet50(128, 64);
  CpuDisparityNetwork net(g, randomWeights(g, kSeed));
  net.run(testImage(128, 64));
  for (size_t t = 0; t < g.tensors.size(); ++t)
    ASSERT_TRUE(allFinite(net.tensor(int(t)).data)) << g.tensor_names[t] << " (NaN-poisoned)";
  const double conv5 = rms(net.tensor("conv5.b3.conv3").data);
  EXPECT_GT(conv5, 0.1);  // 0.34 with kSeed at 128x64
  EXPECT_LT(conv5, 3.0);
  for (int head : {g.disp1, g.disp2, g.disp3, g.disp4}) {
    std::vector<float> logits = net.tensor(head).data;
    for (float& d : logits) d = std::log(d / (0.3f - d));  // inverse of 0.3 * sigmoid
    const double r = rms(logits);                          // 0.37 .. 0.63 with kSeed at 128x64
    EXPECT_GT(r, 0.1) << g.tensor_names[size_t(head)] << " logits RMS";
    EXPECT_LT(r, 3.0) << g.tensor_names[size_t(head)] << " logits RMS";
  }
  EXPECT_EQ(net.timings().size(), executedOps(g).size());
}

TEST(CpuNetwork, WeightsFromASafetensorsFileGiveTheSameDisparity) {
  const NetworkGraph g = buildMonodepthResnet50(64, 64);
  const NetworkWeights weights = randomWeights(g, kSeed);
  const fs::path file = cnnsvo::test::uniqueTempPath("network_weights", ".safetensors");
  writeSafetensors(file.string(), weights, {{"origin", "test_network"}});
  const NetworkWeights loaded = loadNetworkWeights(file.string(), g);
  fs::remove(file);
  const auto rgb = testImage(64, 64);
  const auto from_memory = CpuDisparityNetwork(g, weights).disparity(rgb);
  const auto from_file = CpuDisparityNetwork(g, loaded, file.string()).disparity(rgb);
  EXPECT_EQ(from_file, from_memory) << "F32 round trip is exact";
}

TEST(CpuNetwork, MisShapedOrMissingWeightsAndWrongInputsAreRejected) {
  const NetworkGraph g = buildMonodepthResnet50(64, 64);
  NetworkWeights w = randomWeights(g, kSeed);
  auto& t = w.at("model/decoder/Conv_3/weights");
  t.shape[2] += 1;
  t.values.resize(size_t(t.shape[0] * t.shape[1] * t.shape[2] * t.shape[3]));
  try {
    CpuDisparityNetwork net(g, w, "bad.safetensors");
    FAIL() << "accepted mis-shaped weights";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("bad.safetensors"), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find("model/decoder/Conv_3/weights"), std::string::npos)
        << e.what();
  }
  // A file with the same fault is rejected when loaded, naming the file.
  const fs::path file = cnnsvo::test::uniqueTempPath("network_bad", ".safetensors");
  writeSafetensors(file.string(), w);
  EXPECT_THROW(loadNetworkWeights(file.string(), g), InputError);
  fs::remove(file);
  w.erase("model/encoder/Conv_64/biases");
  EXPECT_THROW(CpuDisparityNetwork(g, w), InputError);
  // The input must have the network's size.
  CpuDisparityNetwork net(g, randomWeights(g, kSeed));
  EXPECT_THROW(net.disparity(std::vector<float>(10)), std::invalid_argument);
}

// ---------------------------------------------------------------- Vulkan executor

TEST_F(VulkanNetworkTest, MatchesCpuAt128x64OnAllFourHeads) {
  expectVulkanMatchesCpu(*ctx_, 128, 64, true, gpu::ConvAlgorithm::Winograd);
}

TEST_F(VulkanNetworkTest, MatchesCpuAt256x128) {
  expectVulkanMatchesCpu(*ctx_, 256, 128, false, gpu::ConvAlgorithm::Winograd);
}

TEST_F(VulkanNetworkTest, MatchesCpuWithDirectConvolutionsOnly) {
  expectVulkanMatchesCpu(*ctx_, 128, 64, true, gpu::ConvAlgorithm::Direct);
}

TEST_F(VulkanNetworkTest, OneRecordingReSubmittedPerInputWithTimingsPerLayer) {
  const NetworkGraph g = buildMonodepthResnet50(128, 64);
  VulkanDisparityNetwork net(*ctx_, g, randomWeights(g, kSeed));
  EXPECT_EQ(net.dispatchCount(), recordedDispatches(g, gpu::ConvAlgorithm::Winograd))
      << "the whole network in one sequence";
  const auto a = testImage(128, 64, 0.0f), b = testImage(128, 64, 1.5f);
  const auto disp_a = net.disparity(a);
  const auto disp_b = net.disparity(b);
  EXPECT_EQ(net.disparity(a), disp_a) << "a re-run of the same input is bit-identical";
  EXPECT_GT(relL2(disp_b, disp_a), 1e-3) << "the second input was uploaded and used";
  if (!ctx_->timestampsSupported()) GTEST_SKIP() << "no timestamps on this queue";
  const auto timings = net.timings();
  const auto ops = executedOps(g);
  ASSERT_EQ(timings.size(), ops.size());
  for (size_t i = 0; i < ops.size(); ++i) {
    EXPECT_EQ(timings[i].name, timingName(*ops[i]));
    EXPECT_GE(timings[i].ms, 0.0);
    EXPECT_DOUBLE_EQ(timings[i].flops, opFlops(*ops[i], g));
  }
}

TEST_F(VulkanNetworkTest, CameraImagePathRunsInputPreparationOnTheDevice) {
  // disparityFromImage records input_prep.comp in front of the network; its disparity must be
  // the network's on the twin-prepared input, and switching paths re-records correctly.
  const NetworkGraph g = buildMonodepthResnet50(128, 64);
  VulkanDisparityNetwork net(*ctx_, g, randomWeights(g, kSeed));
  std::vector<std::uint8_t> bgr(size_t(3) * 301 * 97);
  for (size_t i = 0; i < bgr.size(); ++i) bgr[i] = std::uint8_t((i * 2654435761u) >> 24);
  const kernels::ImageU8View image{bgr.data(), 301, 97, 3 * 301, kernels::PixelOrder::Bgr};
  for (auto filter : {kernels::ResizeFilter::Area, kernels::ResizeFilter::Bilinear}) {
    const auto prepared = kernels::prepareInput(image, 128, 64, filter).data;
    net.fillActivations(std::numeric_limits<float>::quiet_NaN());
    const auto from_image = net.disparityFromImage(image, filter);
    EXPECT_EQ(net.dispatchCount(), recordedDispatches(g, gpu::ConvAlgorithm::Winograd) + 1);
    EXPECT_LE(relL2(net.downloadTensor(g.input), prepared), 1e-6) << "prepared on the device";
    const auto from_floats = net.disparity(prepared);
    EXPECT_EQ(net.dispatchCount(), recordedDispatches(g, gpu::ConvAlgorithm::Winograd))
        << "re-recorded without preparation";
    EXPECT_LE(relL2(from_image, from_floats), 1e-5);
  }
  if (ctx_->timestampsSupported()) {
    net.disparityFromImage(image, kernels::ResizeFilter::Bilinear);
    ASSERT_FALSE(net.timings().empty());
    EXPECT_EQ(net.timings().front().name, "prepare_input");
  }
}

TEST_F(VulkanNetworkTest, AnImageThePreparationRefusesLeavesTheNetworkUsable) {
  // A 80x shrink is more taps than input_prep.comp takes: that recording throws half way. The
  // next image, of the layout recorded before it, must be recorded again and run.
  const NetworkGraph g = buildMonodepthResnet50(64, 64);
  VulkanDisparityNetwork net(*ctx_, g, randomWeights(g, kSeed));
  std::vector<std::uint8_t> grey(size_t(301) * 97), wide(size_t(64 * 80) * 64, 7);
  for (size_t i = 0; i < grey.size(); ++i) grey[i] = std::uint8_t((i * 2654435761u) >> 24);
  const kernels::ImageU8View image{grey.data(), 301, 97, 301, kernels::PixelOrder::Grey};
  const kernels::ImageU8View refused{wide.data(), 64 * 80, 64, 64 * 80, kernels::PixelOrder::Grey};
  const auto first = net.disparityFromImage(image, kernels::ResizeFilter::Area);
  EXPECT_THROW(net.disparityFromImage(refused, kernels::ResizeFilter::Area), std::invalid_argument);
  net.fillActivations(std::numeric_limits<float>::quiet_NaN());
  EXPECT_EQ(net.disparityFromImage(image, kernels::ResizeFilter::Area), first);
  EXPECT_THROW(net.disparityFromImage(refused, kernels::ResizeFilter::Area), std::invalid_argument);
  EXPECT_EQ(net.disparity(kernels::prepareInput(image, 64, 64, kernels::ResizeFilter::Area).data).size(),
            first.size()) << "the float path runs after a refused image too";
}

TEST_F(VulkanNetworkTest, TheStagedPathOfADiscreteGpuGivesTheMappedPathsDisparity) {
  // A discrete GPU's device-local memory is not mapped: weights, the per-frame input and the
  // disparity go through staging copies. Forced on lavapipe, both entry points must give the
  // mapped path's disparity bit for bit, from activations poisoned through staging too.
  const NetworkGraph g = buildMonodepthResnet50(128, 64);
  const NetworkWeights weights = randomWeights(g, kSeed);
  gpu::AllocatorOptions staged;
  staged.map_device_local = false;
  VulkanDisparityNetwork mapped_net(*ctx_, g, weights);
  VulkanDisparityNetwork staged_net(*ctx_, g, weights, "randomWeights", gpu::ConvAlgorithm::Winograd, staged);
  const auto rgb = testImage(128, 64);
  std::vector<std::uint8_t> grey(size_t(301) * 97);
  for (size_t i = 0; i < grey.size(); ++i) grey[i] = std::uint8_t((i * 2654435761u) >> 24);
  const kernels::ImageU8View image{grey.data(), 301, 97, 301, kernels::PixelOrder::Grey};
  const float nan = std::numeric_limits<float>::quiet_NaN();
  mapped_net.fillActivations(nan);
  staged_net.fillActivations(nan);
  const auto staged_disp = staged_net.disparity(rgb);
  ASSERT_TRUE(allFinite(staged_disp));
  EXPECT_EQ(staged_disp, mapped_net.disparity(rgb));
  staged_net.fillActivations(nan);
  const auto staged_image = staged_net.disparityFromImage(image, kernels::ResizeFilter::Area);
  ASSERT_TRUE(allFinite(staged_image));
  EXPECT_EQ(staged_image, mapped_net.disparityFromImage(image, kernels::ResizeFilter::Area));
  EXPECT_EQ(staged_net.downloadTensor(g.disp2), mapped_net.downloadTensor(g.disp2));
}

TEST_F(VulkanNetworkTest, MisShapedWeightsAreRejectedBeforeTheDeviceIsUsed) {
  const NetworkGraph g = buildMonodepthResnet50(64, 64);
  NetworkWeights w = randomWeights(g, kSeed);
  w.at("model/encoder/Conv/biases").shape = {63};
  EXPECT_THROW(VulkanDisparityNetwork(*ctx_, g, w, "bad.safetensors"), InputError);
}
