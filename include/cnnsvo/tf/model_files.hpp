#pragma once
// What a user hands cnnsvo-convert: a checkpoint prefix (model_city2kitti_resnet, with
// .index and .data-* beside it), the .index file itself, a frozen GraphDef (.pb), or a
// SavedModel folder (saved_model.pb + variables/variables.*). One interface over all four.
#include <functional>
#include <string>

#include "cnnsvo/tf/tensor.hpp"

namespace cnnsvo::tf {

enum class ModelFormat { TensorBundle, FrozenGraph, SavedModel };

struct ModelFiles {
  ModelFormat format = ModelFormat::TensorBundle;
  std::string input;          // as the user named it
  std::string bundle_prefix;  // TensorBundle, SavedModel (empty when it has no variables)
  std::string graph_path;     // FrozenGraph, SavedModel
};

// Which of the four `input` is; InputError naming it when it is none (missing path, a folder
// without saved_model.pb, a prefix without .index).
ModelFiles identifyModelFiles(const std::string& input);

const char* formatName(ModelFormat format);

// Where a tensor came from: a checkpoint variable or a graph's Const node.
enum class TensorOrigin { Variable, Constant };

// Calls `visit` for every tensor: the bundle's variables (key order), then the graphs' Const
// nodes (file order). Values are read, and their CRCs checked, only for tensors whose name
// `want_values` accepts; the others come with has_values false.
void forEachTensor(const ModelFiles& files, const std::function<bool(const std::string&)>& want_values,
                   const std::function<void(Tensor&&, TensorOrigin)>& visit);

}  // namespace cnnsvo::tf
