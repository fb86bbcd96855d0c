// cnnsvo-convert: the authors' trained monodepth networks, as TensorFlow files, to the
// safetensors weights the network reads, without TensorFlow.
//
//   cnnsvo-convert INPUT --list                  every tensor: name, dtype, shape, origin
//   cnnsvo-convert INPUT [-o OUT.safetensors]     keep the 162 convolution tensors, check, write
//
// INPUT: a checkpoint prefix (model_city2kitti_resnet), its .index file, a frozen GraphDef (.pb)
// or a SavedModel folder. The default output is the input's name with .safetensors, in the
// current folder.
#include <CLI/CLI.hpp>
#include <cstring>
#include <filesystem>
#include <iostream>
#include <sstream>

#include "command_line.hpp"
#include "cnnsvo/error.hpp"
#include "cnnsvo/tf/model_files.hpp"
#include "cnnsvo/tf/monodepth_conversion.hpp"
#include "output_folder.hpp"

using namespace cnnsvo;

namespace {
// Up to four values of a small numeric tensor, for a glance at scalars in --list.
std::string valuePreview(const tf::Tensor& t) {
  if (!t.has_values || t.elements() > 4) return "";
  std::ostringstream s;
  s << " =";
  if (t.dtype == tf::DataType::String) {
    for (const auto& str : t.strings) s << " \"" << (str.size() > 40 ? str.substr(0, 40) + "..." : str) << '"';
    return s.str();
  }
  if (t.dtype == tf::DataType::Float || t.dtype == tf::DataType::Double ||
      t.dtype == tf::DataType::Half || t.dtype == tf::DataType::BFloat16) {
    for (const float v : t.floats(t.name)) s << ' ' << v;
  } else if (t.dtype == tf::DataType::Int32 || t.dtype == tf::DataType::Int64) {
    const std::size_t size = tf::dataTypeSize(t.dtype);
    for (std::int64_t i = 0; i < t.elements(); ++i) {
      std::int64_t v = 0;
      std::memcpy(&v, t.data.data() + i * size, size);
      if (size == 4) v = std::int32_t(v);
      s << ' ' << v;
    }
  } else {
    return "";
  }
  return s.str();
}

int list(const tf::ModelFiles& files) {
  std::cout << files.input << ": " << tf::formatName(files.format) << "\n";
  int count = 0, kept = 0;
  // Every value is read: that checks each tensor's CRC as a side effect of listing.
  tf::forEachTensor(files, [](const std::string&) { return true; },
                    [&](tf::Tensor&& t, tf::TensorOrigin origin) {
                      ++count;
                      kept += tf::isMonodepthConvTensor(t.name);
                      std::cout << t.name << "  " << tf::dataTypeName(t.dtype) << "  "
                                << tf::shapeText(t.shape) << "  "
                                << (origin == tf::TensorOrigin::Variable ? "variable" : "const")
                                << valuePreview(t) << "\n";
                    });
  std::cout << count << " tensors; " << kept << " named like the network's convolutions\n";
  return 0;
}

// Every file the conversion reads: the input, the graph, and the checkpoint's index and data
// shards (PREFIX.data-00000-of-00001 ...), none of which the output may replace.
std::vector<apps::NamedInput> modelInputs(const tf::ModelFiles& files) {
  std::vector<apps::NamedInput> inputs{{"INPUT", files.input}, {"INPUT", files.graph_path}};
  if (files.bundle_prefix.empty()) return inputs;
  inputs.push_back({"INPUT", files.bundle_prefix + ".index"});
  namespace fs = std::filesystem;
  const fs::path prefix(files.bundle_prefix);
  const std::string shard_start = prefix.filename().string() + ".data-";
  std::error_code ec;
  for (const auto& entry : fs::directory_iterator(prefix.parent_path().empty() ? fs::path(".") : prefix.parent_path(), ec))
    if (entry.path().filename().string().rfind(shard_start, 0) == 0)
      inputs.push_back({"INPUT (a data shard)", entry.path()});
  return inputs;
}

int convert(const tf::ModelFiles& files, std::string out) {
  if (out.empty()) {  // model_city2kitti_resnet(.index) -> model_city2kitti_resnet.safetensors
    // Absolute first: "." and ".." name the folder they stand for.
    std::filesystem::path name = std::filesystem::absolute(files.input).lexically_normal();
    if (name.filename().empty()) name = name.parent_path();  // a folder given with a slash
    const std::string ext = name.extension().string();
    if (ext == ".index" || ext == ".pb") name.replace_extension();
    out = name.filename().string() + ".safetensors";
  }
  apps::requireNotAnInput(out, "--output", modelInputs(files));
  apps::requireWritableFile(out, "--output");  // before the model is read (seconds, 700 MB)
  const depth::NetworkWeights weights = tf::monodepthWeights(files);
  std::int64_t parameters = 0;
  for (const auto& [name, t] : weights) parameters += std::int64_t(t.values.size());
  depth::writeSafetensors(out, weights, {{"source", files.input}, {"converted_by", "cnnsvo-convert"}});
  std::cout << files.input << ": " << tf::formatName(files.format) << ": " << weights.size()
            << " tensors, " << parameters << " parameters -> " << out << "\n";
  return 0;
}
}  // namespace

int main(int argc, char** argv) {
  CLI::App app{"Convert monodepth TensorFlow checkpoints, frozen graphs and SavedModels to safetensors"};
  std::string input, out;
  bool list_only = false;
  app.add_option("INPUT", input,
                 "checkpoint prefix, .index file, frozen graph (.pb) or SavedModel folder")
      ->required();
  app.add_flag("--list", list_only, "print every tensor's name, dtype and shape; write nothing");
  auto* output = app.add_option("-o,--output", out, "output safetensors file (default: INPUT's name .safetensors)");
  if (const auto status = apps::parseCommandLine(app, argc, argv)) return *status;
  try {
    if (list_only && output->count() > 0)
      throw InputError("-o", out + " with --list", "no output (--list writes nothing; drop one of them)");
    const tf::ModelFiles files = tf::identifyModelFiles(input);
    // A SavedModel may hold constants only, but one whose variables/ went missing in a copy
    // would list or convert without its weights and say nothing.
    if (files.format == tf::ModelFormat::SavedModel && files.bundle_prefix.empty())
      std::cerr << "cnnsvo-convert: warning: " << input
                << " has no variables/variables.index: only the graph's constants are read" << std::endl;
    return apps::stdoutStatus("cnnsvo-convert", list_only ? list(files) : convert(files, out));
  } catch (const InputError& e) {
    std::cerr << "cnnsvo-convert: error: " << e.what() << std::endl;
    return 2;
  } catch (const std::exception& e) {
    std::cerr << "cnnsvo-convert: error: " << apps::errorMessage(e) << std::endl;
    return 1;
  }
}
