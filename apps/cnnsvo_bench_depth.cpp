// cnnsvo-bench-depth: times the monodepth ResNet50 on a Vulkan device (or, with --cpu, the
// kernels twin) with random weights, layer by layer, against the 37 ms keyframe budget. With
// --verify it also checks the device's disparity against the CPU twin on the same image, so a
// timing from a new GPU is known to be the timing of a correct network.
// Links only Vulkan and the C++ standard library dynamically (static libstdc++/libgcc), so the
// binary can be copied to a GPU machine that has nothing else installed.
#include <CLI/CLI.hpp>
#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <iostream>
#include <memory>
#include <nlohmann/json.hpp>
#include <limits>
#include <optional>

#include "command_line.hpp"
#include "progress_bar.hpp"
#include "cnnsvo/depth/cpu_network.hpp"
#include "cnnsvo/depth/twin_comparison.hpp"
#include "cnnsvo/depth/vulkan_network.hpp"
#include "cnnsvo/error.hpp"
#include "size_option.hpp"
#include "cnnsvo/statistics.hpp"

using namespace cnnsvo;

namespace {
constexpr double kBudgetMs = 37.0;        // DESIGN.md: one 512x256 keyframe in a vehicle
constexpr std::uint32_t kWeightSeed = 1;  // fixed: every run times the same network

std::string cpuName() {
  std::ifstream in("/proc/cpuinfo");
  for (std::string line; std::getline(in, line);)
    if (line.rfind("model name", 0) == 0) return line.substr(line.find(':') + 2);
  return "unknown CPU";
}

// What a keyframe hands the network: a KITTI-sized 8-bit BGR camera image, deterministic and
// textured (the timing does not depend on the values). The input preparation (resize to the
// network size, RGB float) is part of every timed run.
constexpr int kCameraWidth = 1241, kCameraHeight = 376;
std::string inputDescription() {
  return std::to_string(kCameraWidth) + "x" + std::to_string(kCameraHeight) +
         " 8-bit BGR camera image, bilinear resize (input preparation is the first layer)";
}
std::vector<std::uint8_t> benchImage() {
  std::vector<std::uint8_t> bgr(size_t(3) * kCameraWidth * kCameraHeight);
  for (size_t i = 0; i < bgr.size(); ++i)
    bgr[i] = std::uint8_t(128.0f + 100.0f * std::sin(0.013f * float(i)));
  return bgr;
}

kernels::ImageU8View benchView(const std::vector<std::uint8_t>& bgr) {
  return {bgr.data(), kCameraWidth, kCameraHeight, size_t(3) * kCameraWidth,
          kernels::PixelOrder::Bgr};
}

struct Measurement {
  std::vector<double> run_ms;              // wall time of each timed run
  std::vector<depth::LayerTiming> layers;  // per layer: median ms over the runs
  std::uint64_t device_bytes = 0;          // Vulkan: device memory the network holds (0: CPU)
};

// One warm-up, then `runs` timed runs; `timings` gives the per-layer times of the last run.
template <class Network, class Timings>
Measurement measure(Network& net, int runs, Timings timings) {
  const auto bgr = benchImage();
  const kernels::ImageU8View image = benchView(bgr);
  net.disparityFromImage(image, kernels::ResizeFilter::Bilinear);
  Measurement m;
  std::vector<std::vector<double>> per_layer;
  apps::ProgressBar progress("timed runs", size_t(runs), "runs");  // seconds each on lavapipe
  for (int r = 0; r < runs; ++r) {
    const auto t0 = std::chrono::steady_clock::now();
    net.disparityFromImage(image, kernels::ResizeFilter::Bilinear);
    m.run_ms.push_back(
        std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count());
    const std::vector<depth::LayerTiming> t = timings(net);
    if (m.layers.empty()) m.layers = t;
    per_layer.resize(t.size());
    for (size_t i = 0; i < t.size(); ++i) per_layer[i].push_back(t[i].ms);
    progress.update(size_t(r + 1));
  }
  for (size_t i = 0; i < m.layers.size(); ++i) m.layers[i].ms = median(per_layer[i]);
  return m;
}

// The device's disp1 against the CPU twin's on the bench image. The activations are poisoned
// with NaN first, so an element no shader writes shows as non-finite.
struct Verification {
  depth::TwinComparison comparison;
  double cpu_ms = 0;
};

Verification verifyAgainstCpu(depth::VulkanDisparityNetwork& gpu, const depth::NetworkGraph& graph,
                              const depth::NetworkWeights& weights) {
  const auto bgr = benchImage();
  const auto filter = kernels::ResizeFilter::Bilinear;
  gpu.fillActivations(std::numeric_limits<float>::quiet_NaN());
  const std::vector<float> device = gpu.disparityFromImage(benchView(bgr), filter);
  std::fprintf(stderr, "checking against the CPU twin (one thread; seconds to a minute)\n");
  depth::CpuDisparityNetwork cpu(graph, weights, "random weights");
  const auto t0 = std::chrono::steady_clock::now();
  const std::vector<float> twin = cpu.disparityFromImage(benchView(bgr), filter);
  const auto t1 = std::chrono::steady_clock::now();
  return {depth::compareWithTwin(device, twin),
          std::chrono::duration<double, std::milli>(t1 - t0).count()};
}

void printVerification(FILE* out, const Verification& v) {
  const depth::TwinComparison& c = v.comparison;
  std::fprintf(out,
               "check against the CPU twin (disp1, %zu values, NaN-poisoned): relative L2 %.2e, "
               "max |diff| %.2e, %zu not finite%s (CPU twin %.0f ms): %s (tolerance %.0e)\n",
               c.elements, c.rel_l2, c.max_abs, c.non_finite,
               c.size_mismatch ? ", sizes differ" : "", v.cpu_ms, c.passed() ? "pass" : "FAILED",
               depth::TwinComparison::kTolerance);
}

double layerSum(const std::vector<depth::LayerTiming>& layers) {
  double s = 0;
  for (const auto& l : layers) s += l.ms;
  return s;
}

double gflops(const depth::LayerTiming& l) { return l.ms > 0 ? l.flops / (l.ms * 1e6) : 0.0; }

void printTable(FILE* out, const std::string& device, const std::string& size, int runs,
                const std::string& conv3x3, const Measurement& m) {
  const double sum = layerSum(m.layers), med = median(m.run_ms);
  std::fprintf(out,
               "cnnsvo-bench-depth: monodepth ResNet50 %s, random weights (seed %u), %d run%s "
               "after 1 warm-up\n",
               size.c_str(), kWeightSeed, runs, runs == 1 ? "" : "s");
  std::fprintf(out, "machine: %s\ndevice: %s\ninput: %s\n3x3 stride-1 convolutions: %s\n",
               cpuName().c_str(), device.c_str(), inputDescription().c_str(), conv3x3.c_str());
  std::fprintf(out, "%-4s %-24s %10s %9s %7s\n", "#", "layer", "ms", "GFLOP/s", "%");
  for (size_t i = 0; i < m.layers.size(); ++i) {
    const auto& l = m.layers[i];
    std::fprintf(out, "%-4zu %-24s %10.2f %9.2f %7.2f\n", i, l.name.c_str(), l.ms, gflops(l),
                 sum > 0 ? 100.0 * l.ms / sum : 0.0);
  }
  double flops = 0;
  for (const auto& l : m.layers) flops += l.flops;
  std::fprintf(out, "sum of layers: %.1f ms (%.1f GFLOP, %.2f GFLOP/s)\n", sum, flops * 1e-9,
               sum > 0 ? flops / (sum * 1e6) : 0.0);
  std::fprintf(out, "median of %d run%s (image upload + network + download, wall): %.1f ms\n", runs,
               runs == 1 ? "" : "s", med);
  if (m.device_bytes > 0)
    std::fprintf(out, "device memory: %.1f MiB (weights, activations, scratch, image upload)\n",
                 double(m.device_bytes) / (1024.0 * 1024.0));
  if (med <= kBudgetMs)
    std::fprintf(out, "verdict: within the %.0f ms budget (%.1f ms to spare)\n", kBudgetMs,
                 kBudgetMs - med);
  else
    std::fprintf(out, "verdict: over the %.0f ms budget, %.1fx too slow\n", kBudgetMs,
                 med / kBudgetMs);
}

nlohmann::json toJson(const std::string& device, const std::string& size, int runs,
                      const std::string& conv3x3, const Measurement& m) {
  const double sum = layerSum(m.layers);
  nlohmann::json layers = nlohmann::json::array();
  for (const auto& l : m.layers)
    layers.push_back({{"name", l.name},
                      {"ms", l.ms},
                      {"gflops", gflops(l)},
                      {"percent", sum > 0 ? 100.0 * l.ms / sum : 0.0}});
  return {{"device", device}, {"machine", cpuName()},          {"size", size},
          {"runs", runs},     {"median_ms", median(m.run_ms)}, {"budget_ms", kBudgetMs},
          {"input", inputDescription()}, {"conv3x3", conv3x3}, {"device_bytes", m.device_bytes},
          {"layers", layers}};
}

int bench(const std::string& size_text, int runs, std::optional<std::uint32_t> device_index,
          bool cpu, bool verify, bool json, const std::string& conv3x3_text, bool conv3x3_given) {
  // Options for a Vulkan run are refused with --cpu rather than ignored.
  if (cpu && verify) throw InputError("--verify", "with --cpu", "a Vulkan run to check (drop --cpu)");
  if (cpu && device_index)
    throw InputError("--device", std::to_string(*device_index) + " with --cpu", "a Vulkan run (drop --cpu)");
  if (cpu && conv3x3_given)
    throw InputError("--conv3x3", conv3x3_text + " with --cpu",
                     "a Vulkan run (the CPU twin convolves directly; drop --cpu)");
  if (conv3x3_text != "winograd" && conv3x3_text != "direct")
    throw InputError("--conv3x3", conv3x3_text, "winograd or direct");
  // The CPU twin always convolves directly.
  const std::string conv3x3 = cpu ? "direct" : conv3x3_text;
  const auto algorithm =
      conv3x3 == "winograd" ? gpu::ConvAlgorithm::Winograd : gpu::ConvAlgorithm::Direct;
  if (runs < 1) throw InputError("--runs", std::to_string(runs), "at least 1");
  const auto [w, h] = apps::parseSize(size_text, "--size");
  depth::requireNetworkInputSize(w, h, "--size");
  const depth::NetworkGraph graph = depth::buildMonodepthResnet50(w, h);
  const depth::NetworkWeights weights = depth::randomWeights(graph, kWeightSeed);
  const std::string size = std::to_string(w) + "x" + std::to_string(h);
  Measurement m;
  std::string device;
  std::optional<Verification> verification;
  if (cpu) {
    depth::CpuDisparityNetwork net(graph, weights, "random weights");
    device = "CPU twin (kernels/, one thread)";
    m = measure(net, runs, [](const depth::CpuDisparityNetwork& n) { return n.timings(); });
  } else {
    gpu::ContextOptions options;
    options.device_index = device_index;
    options.print_device = false;  // named in the table header instead
    gpu::Context context(options);
    device = gpu::describe(context.deviceInfo());
    depth::VulkanDisparityNetwork net(context, graph, weights, "random weights", algorithm);
    m = measure(net, runs, [](const depth::VulkanDisparityNetwork& n) { return n.timings(); });
    m.device_bytes = net.deviceBytes();
    if (verify) verification = verifyAgainstCpu(net, graph, weights);
  }
  FILE* table = json ? stderr : stdout;
  printTable(table, device, size, runs, conv3x3, m);
  if (verification) printVerification(table, *verification);
  if (json) {
    nlohmann::json j = toJson(device, size, runs, conv3x3, m);
    j["version"] = apps::buildVersion();
    if (verification) {
      const depth::TwinComparison& c = verification->comparison;
      j["check"] = {{"passed", c.passed()},       {"rel_l2", c.rel_l2},
                    {"max_abs", c.max_abs},       {"non_finite", c.non_finite},
                    {"elements", c.elements},     {"size_mismatch", c.size_mismatch},
                    {"tolerance", depth::TwinComparison::kTolerance}, {"cpu_ms", verification->cpu_ms}};
    }
    std::cout << j.dump() << std::endl;
  }
  return verification && !verification->comparison.passed() ? 1 : 0;
}
}  // namespace

int main(int argc, char** argv) {
  CLI::App app{"Time the monodepth ResNet50 layer by layer on a Vulkan device (random weights)"};
  std::string size = "512x256";
  int runs = 3;
  std::optional<std::uint32_t> device;
  bool cpu = false, verify = false, json = false;
  std::string conv3x3 = "winograd";
  app.add_option("--size", size, "network input WIDTHxHEIGHT (multiples of 64)")
      ->capture_default_str();
  app.add_option("--runs", runs, "timed runs after one warm-up")->capture_default_str();
  app.add_option("--device", device, "Vulkan device index (default: the fastest kind present)");
  app.add_flag("--cpu", cpu, "time the CPU twin (kernels/) instead of Vulkan");
  app.add_flag("--verify", verify,
               "also check the device's disparity against the CPU twin on the same image (exit 1 "
               "if it differs)");
  auto* conv3x3_option = app.add_option("--conv3x3", conv3x3,
                 "3x3 stride-1 convolutions on Vulkan: winograd (F(2x2,3x3)) or direct")
      ->capture_default_str();
  app.add_flag("--json", json, "one JSON object on stdout, the table on stderr");
  if (const auto status = apps::parseCommandLine(app, argc, argv)) return *status;
  try {
    return apps::stdoutStatus("cnnsvo-bench-depth", bench(size, runs, device, cpu, verify, json, conv3x3, conv3x3_option->count() > 0));
  } catch (const InputError& e) {
    std::cerr << "cnnsvo-bench-depth: error: " << e.what() << std::endl;
    return 2;
  } catch (const gpu::NoDeviceError& e) {
    std::cerr << "cnnsvo-bench-depth: error: " << e.what() << std::endl;
    return 2;
  } catch (const std::invalid_argument& e) {  // e.g. a size that is not a multiple of 64
    std::cerr << "cnnsvo-bench-depth: error: " << e.what() << std::endl;
    return 2;
  } catch (const std::exception& e) {
    std::cerr << "cnnsvo-bench-depth: error: " << apps::errorMessage(e) << std::endl;
    return 1;
  }
}
