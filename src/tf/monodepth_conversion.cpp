#include "cnnsvo/tf/monodepth_conversion.hpp"

#include <regex>

#include "cnnsvo/depth/monodepth_graph.hpp"
#include "cnnsvo/error.hpp"

namespace cnnsvo::tf {

bool isMonodepthConvTensor(const std::string& name) {
  static const std::regex pattern("model/(encoder|decoder)/Conv(_[0-9]+)?/(weights|biases)");
  return std::regex_match(name, pattern);
}

depth::NetworkWeights monodepthWeights(const ModelFiles& files) {
  depth::NetworkWeights weights;
  forEachTensor(files, isMonodepthConvTensor, [&](Tensor&& t, TensorOrigin) {
    if (!isMonodepthConvTensor(t.name) || weights.count(t.name)) return;
    depth::WeightTensor w;
    w.shape = t.shape;
    w.values = t.floats(files.input);
    weights.emplace(t.name, std::move(w));
  });
  // The weight shapes do not depend on the input size: any multiple of 64 gives the same set.
  depth::validateWeights(weights, depth::buildMonodepthResnet50(512, 256), files.input);
  return weights;
}

}  // namespace cnnsvo::tf
