#pragma once
// One place that builds any DepthPredictor backend from what a user chose on a command line:
// vulkan (the network on the chosen Vulkan device), cpu (the network's C++ twin), files,
// simulated, gt.
#include <cstdint>
#include <memory>
#include <optional>
#include <string>

#include "cnnsvo/depth/depth_predictor.hpp"
#include "cnnsvo/depth/network_depth_predictor.hpp"

namespace cnnsvo::depth {

struct PredictorSpec {
  DepthBackend backend = DepthBackend::Simulated;
  // vulkan and cpu: trained weights (safetensors) or deterministic random ones; exactly one.
  std::string weights;
  std::optional<std::uint32_t> random_seed;
  int net_width = 512, net_height = 256;   // multiples of 64
  std::optional<std::uint32_t> device;     // vulkan: the device index (else the best one)
  NetworkPredictorOptions network;
};

// InputError for weights that are missing, both given or do not fit the graph; NoDeviceError
// (gpu/error.hpp) when vulkan finds no device. The vulkan predictor owns its Vulkan context.
std::unique_ptr<DepthPredictor> makeDepthPredictor(const PredictorSpec& spec);

}  // namespace cnnsvo::depth
