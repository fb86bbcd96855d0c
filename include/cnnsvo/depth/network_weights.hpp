#pragma once
// Weights of the depth network, named as in the TensorFlow checkpoint without ':0'
// (model/encoder/Conv_3/weights in HWIO [kh, kw, cin, cout], .../biases [cout]), stored in
// safetensors files: an 8-byte little-endian header length, a JSON header
// {"name": {"dtype": "F32", "shape": [...], "data_offsets": [begin, end]}, "__metadata__": ...},
// then the data. Converting a monodepth checkpoint is a change of container, not of meaning.
// Standard library and header-only nlohmann-json: part of the network core.
#include <cstdint>
#include <map>
#include <string>
#include <vector>

#include "cnnsvo/depth/monodepth_graph.hpp"

namespace cnnsvo::depth {

struct WeightTensor {
  std::vector<std::int64_t> shape;
  std::vector<float> values;  // row-major in `shape`
};

using NetworkWeights = std::map<std::string, WeightTensor>;

// Reads every tensor (F32, or F16 converted to float). Throws InputError naming the file and
// the tensor for: a missing or short file, a header length beyond the file, invalid JSON, an
// unknown dtype, a shape whose size disagrees with data_offsets, offsets outside the data,
// overlapping tensors.
NetworkWeights readSafetensors(const std::string& path);

// Writes F32 tensors (sorted by name) with an optional __metadata__ string map.
void writeSafetensors(const std::string& path, const NetworkWeights& weights,
                      const std::map<std::string, std::string>& metadata = {});

// Every convolution of `graph` must have .../weights and .../biases of its shape with finite
// values, and nothing else may be there; throws InputError(source, tensor name, what was expected).
void validateWeights(const NetworkWeights& weights, const NetworkGraph& graph,
                     const std::string& source);

// Deterministic He-scaled weights for `graph` (the same on every platform for a seed): uniform
// with the standard deviation sqrt(2 / fan_in) before an ELU, sqrt(0.5 / fan_in) for each of the
// two linear branches of a residual sum, sqrt(1 / fan_in) before the disparity sigmoid, so
// activations stay of order 1 through the 81 layers; small uniform biases.
NetworkWeights randomWeights(const NetworkGraph& graph, std::uint32_t seed);

// Converts an IEEE half-precision value to float.
float halfToFloat(std::uint16_t h);

}  // namespace cnnsvo::depth
