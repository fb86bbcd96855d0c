#include "cnnsvo/tf/model_files.hpp"

#include <filesystem>
#include <fstream>
#include <iterator>

#include "cnnsvo/error.hpp"
#include "file_bytes.hpp"
#include "cnnsvo/tf/graph_def.hpp"
#include "cnnsvo/tf/tensor_bundle.hpp"

namespace cnnsvo::tf {

namespace fs = std::filesystem;

namespace {
bool endsWith(const std::string& s, const std::string& suffix) {
  return s.size() >= suffix.size() && s.compare(s.size() - suffix.size(), suffix.size(), suffix) == 0;
}

}  // namespace

const char* formatName(ModelFormat format) {
  switch (format) {
    case ModelFormat::TensorBundle: return "TensorFlow tensor bundle (checkpoint)";
    case ModelFormat::FrozenGraph: return "frozen GraphDef";
    case ModelFormat::SavedModel: return "SavedModel";
  }
  return "?";
}

ModelFiles identifyModelFiles(const std::string& input) {
  ModelFiles m;
  m.input = input;
  if (fs::is_directory(input)) {
    m.format = ModelFormat::SavedModel;
    m.graph_path = (fs::path(input) / "saved_model.pb").string();
    if (!fs::is_regular_file(m.graph_path))
      throw InputError(input, "saved_model.pb", "a SavedModel folder holding saved_model.pb");
    const std::string variables = (fs::path(input) / "variables" / "variables").string();
    if (isTensorBundlePrefix(variables)) m.bundle_prefix = variables;
    return m;
  }
  if (endsWith(input, ".index") && fs::is_regular_file(input)) {
    m.bundle_prefix = input.substr(0, input.size() - 6);
    return m;
  }
  if (endsWith(input, ".pb") && fs::is_regular_file(input)) {
    const bool saved_model = fs::path(input).filename() == "saved_model.pb";
    if (saved_model) {  // its folder ("." for a bare file name) holds the variables
      const fs::path folder = fs::path(input).parent_path();
      return identifyModelFiles(folder.empty() ? std::string(".") : folder.string());
    }
    m.format = ModelFormat::FrozenGraph;
    m.graph_path = input;
    return m;
  }
  if (isTensorBundlePrefix(input)) {
    m.bundle_prefix = input;
    return m;
  }
  throw InputError(input, "",
                   "a checkpoint prefix (with PREFIX.index), a .index file, a .pb frozen graph or "
                   "a SavedModel folder");
}

void forEachTensor(const ModelFiles& files, const std::function<bool(const std::string&)>& want_values,
                   const std::function<void(Tensor&&, TensorOrigin)>& visit) {
  if (!files.bundle_prefix.empty()) {
    const TensorBundle bundle(files.bundle_prefix);
    for (const auto& entry : bundle.entries()) {
      if (want_values(entry.name)) {
        visit(bundle.read(entry), TensorOrigin::Variable);
      } else {
        Tensor t;
        t.name = entry.name;
        t.dtype = entry.dtype;
        t.shape = entry.shape;
        visit(std::move(t), TensorOrigin::Variable);
      }
    }
  }
  if (files.graph_path.empty()) return;
  const std::string bytes = detail::readFileBytes(files.graph_path);
  std::vector<std::string_view> graphs;
  if (files.format == ModelFormat::SavedModel)
    graphs = savedModelGraphs(bytes, files.graph_path);
  else
    graphs.push_back(bytes);
  for (const auto graph : graphs) {
    for (auto& constant : parseGraphDef(graph, files.graph_path).constants) {
      if (!want_values(constant.name)) {
        constant.data.clear();
        constant.has_values = false;
      }
      visit(std::move(constant), TensorOrigin::Constant);
    }
  }
}

}  // namespace cnnsvo::tf
