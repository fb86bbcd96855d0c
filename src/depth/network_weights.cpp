#include "cnnsvo/depth/network_weights.hpp"

#include <algorithm>
#include <cerrno>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <limits>
#include <optional>
#include <nlohmann/json.hpp>
#include <random>
#include <set>

#include "cnnsvo/error.hpp"

namespace cnnsvo::depth {

namespace {
std::string shapeText(const std::vector<std::int64_t>& shape) {
  std::string s = "[";
  for (size_t i = 0; i < shape.size(); ++i) s += (i ? "," : "") + std::to_string(shape[i]);
  return s + "]";
}

std::int64_t elementCount(const std::vector<std::int64_t>& shape) {
  std::int64_t n = 1;
  for (auto d : shape) n *= d;
  return n;
}

// The element count of a file's tensor (its dimensions non-negative), or nothing when it
// exceeds `limit`: checked before each product, so a corrupt shape cannot overflow into a
// count that looks plausible. A zero dimension makes it 0, whatever the others.
std::optional<std::uint64_t> elementCountWithin(const std::vector<std::int64_t>& shape, std::uint64_t limit) {
  if (std::find(shape.begin(), shape.end(), 0) != shape.end()) return 0;
  std::uint64_t n = 1;
  for (auto d : shape) {
    const auto u = std::uint64_t(d);
    if (n > limit / u) return std::nullopt;
    n *= u;
  }
  return n;
}

std::uint64_t readLittleEndian64(const unsigned char* p) {
  std::uint64_t v = 0;
  for (int i = 7; i >= 0; --i) v = (v << 8) | p[i];
  return v;
}
}  // namespace

float halfToFloat(std::uint16_t h) {
  const int sign = (h >> 15) & 1, exponent = (h >> 10) & 0x1f, mantissa = h & 0x3ff;
  float v;
  if (exponent == 0)
    v = std::ldexp(float(mantissa), -24);  // subnormal
  else if (exponent == 31)
    v = mantissa ? std::numeric_limits<float>::quiet_NaN() : std::numeric_limits<float>::infinity();
  else
    v = std::ldexp(float(mantissa | 0x400), exponent - 25);
  return sign ? -v : v;
}

NetworkWeights readSafetensors(const std::string& path) {
  refuseFolder(path, "", "a readable safetensors weight file");
  // A file, not a stream: the whole of it is read, and /dev/zero would never end.
  std::error_code ec;
  if (std::filesystem::exists(path, ec) && !std::filesystem::is_regular_file(path, ec))
    throw InputError(path, "", "a readable safetensors weight file, found no regular file");
  std::ifstream in(path, std::ios::binary);
  if (!in) throw InputError(path, "", "a readable safetensors weight file");
  const std::vector<unsigned char> bytes((std::istreambuf_iterator<char>(in)), {});
  if (bytes.size() < 8) throw InputError(path, "header length", "8 bytes, file is shorter");
  const std::uint64_t header_size = readLittleEndian64(bytes.data());
  if (header_size > bytes.size() - 8)
    throw InputError(path, "header length",
                     "at most the file size, found " + std::to_string(header_size));
  nlohmann::json header;
  try {
    header = nlohmann::json::parse(bytes.begin() + 8, bytes.begin() + 8 + long(header_size));
  } catch (const nlohmann::json::exception& e) {
    throw InputError(path, "header", std::string("valid JSON (") + e.what() + ")");
  }
  if (!header.is_object()) throw InputError(path, "header", "a JSON object of tensors");
  const std::uint64_t data_start = 8 + header_size;
  const std::uint64_t data_size = bytes.size() - data_start;

  NetworkWeights weights;
  std::vector<std::pair<std::uint64_t, std::uint64_t>> ranges;
  for (const auto& [name, info] : header.items()) {
    if (name == "__metadata__") continue;
    WeightTensor t;
    std::string dtype;
    std::uint64_t begin = 0, end = 0;
    try {
      dtype = info.at("dtype").get<std::string>();
      t.shape = info.at("shape").get<std::vector<std::int64_t>>();
      const auto offsets = info.at("data_offsets").get<std::vector<std::uint64_t>>();
      if (offsets.size() != 2) throw std::runtime_error("two data_offsets");
      begin = offsets[0];
      end = offsets[1];
    } catch (const std::exception&) {
      throw InputError(path, name, "dtype, shape and data_offsets [begin, end]");
    }
    if (std::any_of(t.shape.begin(), t.shape.end(), [](auto d) { return d < 0; }))
      throw InputError(path, name, "non-negative dimensions, found " + shapeText(t.shape));
    size_t element_size = 0;
    if (dtype == "F32") element_size = 4;
    else if (dtype == "F16") element_size = 2;
    else throw InputError(path, name, "dtype F32 or F16, found " + dtype);
    const auto within = elementCountWithin(t.shape, std::numeric_limits<std::uint64_t>::max() / element_size);
    if (!within)
      throw InputError(path, name, "a shape of fewer than 2^64 bytes, found " + shapeText(t.shape));
    const std::uint64_t count = *within;
    if (end < begin || end - begin != count * element_size)
      throw InputError(path, name,
                       "data_offsets spanning " + std::to_string(count * element_size) +
                           " bytes for shape " + shapeText(t.shape) + " " + dtype);
    if (end > data_size)
      throw InputError(path, name, "data inside the file (truncated: tensor ends at byte " +
                                       std::to_string(data_start + end) + " of " +
                                       std::to_string(bytes.size()) + ")");
    ranges.emplace_back(begin, end);
    const unsigned char* src = bytes.data() + data_start + begin;
    t.values.resize(count);
    if (element_size == 4) {
      std::memcpy(t.values.data(), src, count * 4);  // little endian, as the format requires
    } else {
      for (std::uint64_t i = 0; i < count; ++i)
        t.values[i] = halfToFloat(std::uint16_t(src[2 * i] | (src[2 * i + 1] << 8)));
    }
    weights.emplace(name, std::move(t));
  }
  // The format's rule: the tensors index the whole data buffer, with no holes. Trailing or
  // unindexed bytes mean a damaged file or one written by something else (a concatenation).
  std::sort(ranges.begin(), ranges.end());
  std::uint64_t covered = 0;
  for (const auto& [begin, end] : ranges) {
    if (begin < covered) throw InputError(path, "data_offsets", "non-overlapping tensors");
    if (begin > covered)
      throw InputError(path, "data_offsets", "tensors that cover the data without holes, found bytes " +
                                                 std::to_string(covered) + " to " + std::to_string(begin) +
                                                 " of no tensor");
    covered = end;
  }
  if (covered != data_size)
    throw InputError(path, "data_offsets", "data that ends with the last tensor, found " +
                                               std::to_string(data_size - covered) + " bytes after it");
  return weights;
}

void writeSafetensors(const std::string& path, const NetworkWeights& weights,
                      const std::map<std::string, std::string>& metadata) {
  nlohmann::json header = nlohmann::json::object();
  std::uint64_t offset = 0;
  for (const auto& [name, t] : weights) {  // std::map: sorted by name
    if (std::int64_t(t.values.size()) != elementCount(t.shape))
      throw InputError(path, name, "as many values as the shape " + shapeText(t.shape) + " has");
    const std::uint64_t size = t.values.size() * 4;
    header[name] = {{"dtype", "F32"}, {"shape", t.shape}, {"data_offsets", {offset, offset + size}}};
    offset += size;
  }
  if (!metadata.empty()) header["__metadata__"] = metadata;
  std::string text = header.dump();
  text.append((8 - text.size() % 8) % 8, ' ');  // keep the data 8-byte aligned
  // Written beside the target and renamed into place: a failed write leaves an existing file
  // as it was.
  const std::string partial = path + ".partial";
  {
    std::ofstream out(partial, std::ios::binary);
    if (!out) throw InputError(path, "", "a writable file (cannot create " + partial + " beside it)");
    const std::uint64_t n = text.size();
    for (int i = 0; i < 8; ++i) out.put(char((n >> (8 * i)) & 0xff));
    out.write(text.data(), std::streamsize(text.size()));
    for (const auto& [name, t] : weights)
      out.write(reinterpret_cast<const char*>(t.values.data()), std::streamsize(t.values.size() * 4));
    out.close();
    if (!out) {
      std::remove(partial.c_str());
      throw InputError(path, "", "a writable file (write failed)");
    }
  }
  if (std::rename(partial.c_str(), path.c_str()) != 0) {
    const std::string why = std::strerror(errno);
    std::remove(partial.c_str());
    throw InputError(path, "", "a path the written file can be renamed to (" + why + ")");
  }
}

void validateWeights(const NetworkWeights& weights, const NetworkGraph& graph,
                     const std::string& source) {
  std::set<std::string> expected;
  for (const Op* op : graph.convolutions()) {
    const auto w_shape = op->weightShape(graph.tensors);
    const std::vector<std::int64_t> b_shape{w_shape[3]};
    for (const auto& [suffix, shape] :
         {std::pair{std::string("/weights"), w_shape}, std::pair{std::string("/biases"), b_shape}}) {
      const std::string name = op->name + suffix;
      expected.insert(name);
      const auto it = weights.find(name);
      if (it == weights.end())
        throw InputError(source, name, "a tensor of shape " + shapeText(shape) + " (missing)");
      if (it->second.shape != shape)
        throw InputError(source, name,
                         "shape " + shapeText(shape) + ", found " + shapeText(it->second.shape));
      // A NaN or infinite weight would turn every disparity into NaN, which the depth
      // conversion clamps to the farthest depth: a flat prior instead of an error.
      const auto& values = it->second.values;
      const auto bad = std::find_if(values.begin(), values.end(),
                                    [](float v) { return !std::isfinite(v); });
      if (bad != values.end())
        throw InputError(source, name,
                         "finite values, found " + std::to_string(*bad) + " at element " +
                             std::to_string(bad - values.begin()));
    }
  }
  for (const auto& [name, t] : weights)
    if (!expected.count(name))
      throw InputError(source, name, "only the network's Conv weights and biases (extra tensor)");
}

namespace {
// Uniform in [-1, 1) from the top 24 bits of mt19937: identical on every platform (the
// standard's distributions are not).
float uniformSigned(std::mt19937& rng) {
  return float(rng() >> 8) * (2.0f / 16777216.0f) - 1.0f;
}
}  // namespace

NetworkWeights randomWeights(const NetworkGraph& graph, std::uint32_t seed) {
  std::mt19937 rng(seed);
  NetworkWeights weights;
  for (const Op* op : graph.convolutions()) {
    const auto shape = op->weightShape(graph.tensors);
    const double fan_in = double(shape[0] * shape[1] * shape[2]);
    const bool residual_branch =
        op->epilogue == Epilogue::ResidualElu || op->label.ends_with(".shortcut");
    const double gain = op->epilogue == Epilogue::Elu ? 2.0 : residual_branch ? 0.5 : 1.0;
    const float half_width = float(std::sqrt(3.0 * gain / fan_in));  // uniform std -> width
    WeightTensor w{shape, std::vector<float>(size_t(elementCount(shape)))};
    for (float& v : w.values) v = half_width * uniformSigned(rng);
    WeightTensor b{{shape[3]}, std::vector<float>(size_t(shape[3]))};
    for (float& v : b.values) v = 0.05f * uniformSigned(rng);
    weights.emplace(op->name + "/weights", std::move(w));
    weights.emplace(op->name + "/biases", std::move(b));
  }
  return weights;
}

}  // namespace cnnsvo::depth
