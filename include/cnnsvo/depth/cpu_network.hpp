#pragma once
// The "cpu" backend: the monodepth network run by the C++ twins in kernels/ (the oracle the
// Vulkan executor is tested against). Walks NetworkGraph::ops in order; concatenation is free
// (network_plan.hpp): producers write into the channel slice of the concat's storage.
// Standard library + kernels only (network core). Single-threaded and unoptimized on purpose:
// it is the straightforward reference, not the fast path.
#include <string>
#include <vector>

#include "cnnsvo/depth/disparity_network.hpp"
#include "cnnsvo/depth/monodepth_graph.hpp"
#include "cnnsvo/depth/network_plan.hpp"
#include "cnnsvo/depth/network_weights.hpp"
#include "kernels/conv2d.hpp"
#include "kernels/tensor.hpp"

namespace cnnsvo::depth {

class CpuDisparityNetwork : public DisparityNetwork {
 public:
  // Validates `weights` against `graph` (InputError naming `source` and the tensor) before
  // anything else, then keeps them in the twin's layout (HWIO, as stored).
  CpuDisparityNetwork(NetworkGraph graph, const NetworkWeights& weights,
                      const std::string& source = "weights");

  std::string describe() const override;
  int inputWidth() const override;
  int inputHeight() const override;
  // Runs the whole network; returns channel 0 of disp1.
  std::vector<float> disparity(const std::vector<float>& rgb) override;

  // Runs the network on `rgb` (3 x H x W planar); every tensor stays available until the next
  // run. All storage is filled with NaN first, so an element no op wrote stays NaN.
  void run(const std::vector<float>& rgb);
  // A tensor of the last run by id or by its name in graph().tensor_names (copied out of its
  // storage slice). Throws std::out_of_range for an unknown name.
  kernels::Tensor tensor(int id) const;
  kernels::Tensor tensor(const std::string& name) const;

  const NetworkGraph& graph() const { return graph_; }
  // Wall time of every executed op of the last run, in execution order.
  const std::vector<LayerTiming>& timings() const { return timings_; }

 private:
  void runOp(const Op& op);
  // The input tensor `id` as a whole Tensor: the storage itself when it is one, else a copy
  // of its slice into `scratch` (the kernels read whole tensors; the copies are the skip
  // tensors conv1..conv4/pool1, small next to the convolutions that read them).
  const kernels::Tensor& input(int id, kernels::Tensor& scratch) const;

  NetworkGraph graph_;
  std::vector<TensorPlacement> placement_;
  std::vector<kernels::Tensor> storage_;       // indexed by tensor id; empty unless a storage
  std::vector<kernels::ConvWeights> weights_;  // indexed by op; empty for non-convs
  std::vector<LayerTiming> timings_;
};

}  // namespace cnnsvo::depth
