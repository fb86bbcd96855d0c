#include "cnnsvo/depth/network_plan.hpp"

#include <stdexcept>

namespace cnnsvo::depth {

namespace {
// parent[t]: the concat tensor that holds t directly, with t's offset in it (-1: none).
struct ConcatParent {
  int concat = -1;
  int offset = 0;
};

std::vector<ConcatParent> directParents(const NetworkGraph& graph) {
  std::vector<ConcatParent> parent(graph.tensors.size());
  for (const Op& op : graph.ops) {
    if (op.kind != OpKind::Concat) continue;
    int offset = 0;
    for (int t : op.inputs) {
      const std::string& name = graph.tensor_names[size_t(t)];
      if (parent[size_t(t)].concat >= 0)
        throw std::invalid_argument("tensor " + name +
                                    " is an input of two concats; free concatenation needs one");
      if (t == graph.input)
        throw std::invalid_argument("the network input " + name + " is a concat input");
      parent[size_t(t)] = {op.output, offset};
      offset += graph.tensors[size_t(t)].channels;
    }
  }
  return parent;
}
}  // namespace

std::vector<TensorPlacement> placeTensors(const NetworkGraph& graph) {
  const auto parent = directParents(graph);
  std::vector<TensorPlacement> placement(graph.tensors.size());
  for (size_t t = 0; t < graph.tensors.size(); ++t) {
    // Follow the chain of enclosing concats to the outermost, adding up the offsets. The graph
    // is acyclic, so the chain ends; its length bounds the loop anyway.
    int storage = int(t), offset = 0;
    for (size_t steps = 0; parent[size_t(storage)].concat >= 0; ++steps) {
      if (steps > graph.tensors.size()) throw std::logic_error("placeTensors: concat cycle");
      offset += parent[size_t(storage)].offset;
      storage = parent[size_t(storage)].concat;
    }
    placement[t] = {storage, offset};
  }
  return placement;
}

NetworkWeights loadNetworkWeights(const std::string& path, const NetworkGraph& graph) {
  NetworkWeights weights = readSafetensors(path);
  validateWeights(weights, graph, path);
  return weights;
}

kernels::ConvWeights convolutionWeights(const Op& op, const NetworkGraph& graph,
                                        const NetworkWeights& weights) {
  const auto shape = op.weightShape(graph.tensors);
  kernels::ConvWeights w{int(shape[0]), int(shape[2]), int(shape[3])};
  w.hwio = weights.at(op.name + "/weights").values;
  w.bias = weights.at(op.name + "/biases").values;
  return w;
}

std::string timingName(const Op& op) { return op.kind == OpKind::Conv ? op.name : op.label; }

double opFlops(const Op& op, const NetworkGraph& graph) {
  if (op.kind != OpKind::Conv) return 0.0;
  const auto w = op.weightShape(graph.tensors);
  const TensorShape& out = graph.tensors[size_t(op.output)];
  return 2.0 * double(out.height) * out.width * double(w[0] * w[1] * w[2] * w[3]);
}

std::vector<const Op*> executedOps(const NetworkGraph& graph) {
  std::vector<const Op*> ops;
  for (const Op& op : graph.ops)
    if (op.kind != OpKind::Concat) ops.push_back(&op);
  return ops;
}

}  // namespace cnnsvo::depth
