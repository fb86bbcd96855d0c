#include "cnnsvo/depth/predictor_factory.hpp"

#include "cnnsvo/depth/cpu_network.hpp"
#include "cnnsvo/depth/monodepth_graph.hpp"
#include "cnnsvo/depth/network_plan.hpp"
#include "cnnsvo/depth/simulated_depth.hpp"
#include "cnnsvo/depth/vulkan_network.hpp"
#include "cnnsvo/error.hpp"

namespace cnnsvo::depth {

namespace {
// The network predictor with the Vulkan context it runs in: the context is declared first so
// that it outlives the network's buffers and pipelines.
class VulkanDepthPredictor : public DepthPredictor {
 public:
  VulkanDepthPredictor(std::unique_ptr<gpu::Context> context, NetworkGraph graph,
                       const NetworkWeights& weights, const std::string& source,
                       const NetworkPredictorOptions& options)
      : context_(std::move(context)),
        predictor_(std::make_unique<VulkanDisparityNetwork>(*context_, std::move(graph), weights, source),
                   options) {}
  std::string describe() const override { return predictor_.describe(); }
  bool fromGroundTruth() const override { return false; }
  cv::Mat predict(const cv::Mat& image, const geometry::PinholeCamera& camera,
                  const FrameContext& frame) override {
    return predictor_.predict(image, camera, frame);
  }

 private:
  std::unique_ptr<gpu::Context> context_;
  NetworkDepthPredictor predictor_;
};

NetworkWeights networkWeights(const PredictorSpec& spec, const NetworkGraph& graph) {
  if (spec.weights.empty() == !spec.random_seed.has_value())
    throw InputError("command line", "--weights / --random-weights",
                     "exactly one of --weights FILE or --random-weights SEED for --depth " +
                         backendName(spec.backend));
  if (!spec.weights.empty()) return loadNetworkWeights(spec.weights, graph);
  return randomWeights(graph, *spec.random_seed);
}
}  // namespace

std::unique_ptr<DepthPredictor> makeDepthPredictor(const PredictorSpec& spec) {
  switch (spec.backend) {
    case DepthBackend::Simulated: return std::make_unique<SimulatedDepthPredictor>();
    case DepthBackend::GroundTruth: return makeGroundTruthDepth();
    case DepthBackend::Files: return makeFileDepth();
    case DepthBackend::None: return makeNoDepth();
    case DepthBackend::Cpu:
    case DepthBackend::Vulkan: break;
  }
  requireNetworkInputSize(spec.net_width, spec.net_height, "--net-size");
  NetworkGraph graph = buildMonodepthResnet50(spec.net_width, spec.net_height);
  const NetworkWeights weights = networkWeights(spec, graph);
  const std::string source = spec.weights.empty() ? "--random-weights" : spec.weights;
  if (spec.backend == DepthBackend::Cpu)
    return std::make_unique<NetworkDepthPredictor>(
        std::make_unique<CpuDisparityNetwork>(std::move(graph), weights, source), spec.network);
  gpu::ContextOptions options;
  options.device_index = spec.device;  // the context prints the chosen device
  return std::make_unique<VulkanDepthPredictor>(std::make_unique<gpu::Context>(options),
                                                std::move(graph), weights, source, spec.network);
}

}  // namespace cnnsvo::depth
