#pragma once
// What both network executors (the CPU twin, cpu_network.hpp, and the Vulkan executor,
// vulkan_network.hpp) share: where each tensor of the graph lives, and loading weights that
// are checked against the graph before anything runs. Standard library only (network core).
//
// Free concatenation: a Concat output is one storage tensor and each of its inputs lives in a
// channel slice of it, so the producers of those inputs write there directly and the Concat op
// itself does nothing at run time. A tensor that is not a Concat input is its own storage.
#include <cstdint>
#include <string>
#include <vector>

#include "cnnsvo/depth/monodepth_graph.hpp"
#include "cnnsvo/depth/network_weights.hpp"
#include "kernels/conv2d.hpp"

namespace cnnsvo::depth {

struct TensorPlacement {
  int storage = -1;        // tensor id of the storage tensor (itself when not in a concat)
  int channel_offset = 0;  // first channel of this tensor inside the storage tensor
  bool isStorage(int self) const { return storage == self; }
};

// One placement per tensor of `graph`. Nested concats resolve to the outermost one. Throws
// std::invalid_argument for a graph that free concatenation cannot serve: a tensor that is an
// input of two concats, or the network input inside a concat.
std::vector<TensorPlacement> placeTensors(const NetworkGraph& graph);

// readSafetensors + validateWeights(graph): a file with a missing, extra or mis-shaped tensor
// is rejected (InputError naming the file and the tensor) before any network is built.
NetworkWeights loadNetworkWeights(const std::string& path, const NetworkGraph& graph);

// The weights of convolution `op` in the CPU twin's layout (HWIO, as stored); `weights` must
// have been validated against `graph`.
kernels::ConvWeights convolutionWeights(const Op& op, const NetworkGraph& graph,
                                        const NetworkWeights& weights);

// One timed step of a run: a convolution by its TF scope ("model/encoder/Conv_3"), other ops by
// their label ("pool1", "upconv6.up"); flops = 2 * multiply-accumulates (0 for non-convs).
struct LayerTiming {
  std::string name;
  double ms = 0.0;
  double flops = 0.0;
};

// The name a run's timing uses for `op` (see LayerTiming).
std::string timingName(const Op& op);
// 2 * multiply-accumulates of a convolution, 0 for other ops.
double opFlops(const Op& op, const NetworkGraph& graph);
// Ops that do work at run time (every op except Concat, which is free).
std::vector<const Op*> executedOps(const NetworkGraph& graph);

}  // namespace cnnsvo::depth
