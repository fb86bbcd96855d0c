#include "cnnsvo/tf/tensor.hpp"

#include <algorithm>
#include <bit>
#include <cstring>

#include "cnnsvo/error.hpp"
#include "cnnsvo/tf/protobuf_wire.hpp"

namespace cnnsvo::tf {

static_assert(std::endian::native == std::endian::little);

std::string dataTypeName(DataType dtype) {
  switch (dtype) {
    case DataType::Float: return "float";
    case DataType::Double: return "double";
    case DataType::Int32: return "int32";
    case DataType::UInt8: return "uint8";
    case DataType::Int16: return "int16";
    case DataType::Int8: return "int8";
    case DataType::String: return "string";
    case DataType::Complex64: return "complex64";
    case DataType::Int64: return "int64";
    case DataType::Bool: return "bool";
    case DataType::BFloat16: return "bfloat16";
    case DataType::UInt16: return "uint16";
    case DataType::Complex128: return "complex128";
    case DataType::Half: return "half";
    case DataType::Resource: return "resource";
    case DataType::Variant: return "variant";
    case DataType::UInt32: return "uint32";
    case DataType::UInt64: return "uint64";
    default: return "dtype " + std::to_string(int(dtype));
  }
}

std::size_t dataTypeSize(DataType dtype) {
  switch (dtype) {
    case DataType::Bool: case DataType::UInt8: case DataType::Int8: case DataType::QInt8:
    case DataType::QUInt8: return 1;
    case DataType::Int16: case DataType::UInt16: case DataType::QInt16: case DataType::QUInt16:
    case DataType::Half: case DataType::BFloat16: return 2;
    case DataType::Float: case DataType::Int32: case DataType::QInt32: case DataType::UInt32:
      return 4;
    case DataType::Double: case DataType::Int64: case DataType::UInt64: case DataType::Complex64:
      return 8;
    case DataType::Complex128: return 16;
    default: return 0;
  }
}

std::string shapeText(const std::vector<std::int64_t>& shape) {
  std::string s = "[";
  for (std::size_t i = 0; i < shape.size(); ++i) s += (i ? "," : "") + std::to_string(shape[i]);
  return s + "]";
}

std::int64_t Tensor::elements() const {
  std::int64_t n = 1;
  for (const auto d : shape) n *= d;
  return n;
}

namespace {
float halfBitsToFloat(std::uint16_t h) {
  const std::uint32_t sign = std::uint32_t(h & 0x8000) << 16;
  const int exponent = (h >> 10) & 0x1f;
  const std::uint32_t mantissa = h & 0x3ff;
  if (exponent == 0) {  // zero or subnormal: mantissa * 2^-24
    const float v = float(mantissa) * 5.9604644775390625e-8f;
    return sign ? -v : v;
  }
  const std::uint32_t bits = exponent == 31 ? sign | 0x7f800000u | (mantissa << 13)
                                            : sign | (std::uint32_t(exponent + 112) << 23) | (mantissa << 13);
  return std::bit_cast<float>(bits);
}
}  // namespace

std::vector<float> Tensor::floats(const std::string& source) const {
  const std::size_t n = std::size_t(elements());
  if (!has_values || data.size() != n * dataTypeSize(dtype) || dataTypeSize(dtype) == 0)
    throw InputError(source, name, "the tensor's " + std::to_string(n) + " values");
  std::vector<float> out(n);
  const char* p = data.data();
  switch (dtype) {
    case DataType::Float:
      std::memcpy(out.data(), p, n * 4);
      break;
    case DataType::Double:
      for (std::size_t i = 0; i < n; ++i) {
        double d;
        std::memcpy(&d, p + 8 * i, 8);
        out[i] = float(d);
      }
      break;
    case DataType::Half:
    case DataType::BFloat16:
      for (std::size_t i = 0; i < n; ++i) {
        std::uint16_t h;
        std::memcpy(&h, p + 2 * i, 2);
        out[i] = dtype == DataType::Half ? halfBitsToFloat(h)
                                         : std::bit_cast<float>(std::uint32_t(h) << 16);
      }
      break;
    default:
      throw InputError(source, name,
                       "a float, half, bfloat16 or double tensor, found " + dataTypeName(dtype) +
                           " (unsupported dtype)");
  }
  return out;
}

namespace {
// Whether the shape has at most kMaxTensorElements elements, multiplied without overflow (a
// shape with a zero dimension has none, whatever the others).
bool withinElementLimit(const std::vector<std::int64_t>& shape) {
  if (std::find(shape.begin(), shape.end(), 0) != shape.end()) return true;
  std::int64_t n = 1;
  for (const auto d : shape) {
    if (n > kMaxTensorElements / d) return false;
    n *= d;
  }
  return true;
}
}  // namespace

std::vector<std::int64_t> parseTensorShape(std::string_view message, const std::string& source) {
  std::vector<std::int64_t> shape;
  WireReader reader(message, source + ": TensorShapeProto");
  WireField f;
  while (reader.next(f)) {
    if (f.number == 3 && f.value != 0)
      throw InputError(source, "tensor_shape", "a known rank (unknown_rank is set)");
    if (f.number != 2) continue;
    expectWireType(f, WireType::Bytes, reader.source());
    std::int64_t size = 0;
    WireReader dim(f.bytes, source + ": TensorShapeProto.dim");
    WireField d;
    while (dim.next(d))
      if (d.number == 1) size = std::int64_t(d.value);
    if (size < 0)
      throw InputError(source, "tensor_shape", "known dimensions, found " + std::to_string(size));
    shape.push_back(size);
  }
  // Checked here, so that Tensor::elements() and every byte count after it cannot overflow and
  // a corrupt shape is refused before anything is allocated for it.
  if (!withinElementLimit(shape))
    throw InputError(source, "tensor_shape",
                     "at most 2^28 elements (the converter's limit; monodepth's largest tensor has "
                     "2.4 million), found " + shapeText(shape));
  return shape;
}

namespace {
// The typed value fields, collected as raw little-endian bytes of the tensor's dtype.
struct TypedValues {
  std::string bytes;
  std::size_t count = 0;
};

template <typename T>
void appendAs(TypedValues& v, T x) {
  v.bytes.append(reinterpret_cast<const char*>(&x), sizeof(T));
  ++v.count;
}

// The TensorProto field that carries values of `dtype` when tensor_content is absent; 0 for
// types whose values this reader does not take from typed fields (strings, complex, handles).
std::uint32_t valueField(DataType dtype) {
  switch (dtype) {
    case DataType::Float: return 5;
    case DataType::Double: return 6;
    case DataType::Int32: case DataType::Int16: case DataType::Int8: case DataType::UInt8:
    case DataType::UInt16: case DataType::QInt8: case DataType::QUInt8: case DataType::QInt16:
    case DataType::QUInt16: case DataType::QInt32: return 7;
    case DataType::Int64: return 10;
    case DataType::Bool: return 11;
    case DataType::Half: case DataType::BFloat16: return 13;
    case DataType::UInt32: return 16;
    case DataType::UInt64: return 17;
    default: return 0;
  }
}

// Appends the values of one typed field as `dtype`'s little-endian bytes.
void appendTypedField(const WireField& f, DataType dtype, TypedValues& v, const std::string& src) {
  if (f.number == 5) {
    std::vector<std::uint32_t> bits;
    appendFixed32(f, bits, src);
    for (auto x : bits) appendAs(v, x);
    return;
  }
  if (f.number == 6) {
    std::vector<std::uint64_t> bits;
    appendFixed64(f, bits, src);
    for (auto x : bits) appendAs(v, x);
    return;
  }
  std::vector<std::uint64_t> ints;  // varints; narrower types keep their low bytes
  appendVarints(f, ints, src);
  for (auto x : ints) {
    switch (dataTypeSize(dtype)) {
      case 1: appendAs(v, std::uint8_t(x)); break;
      case 2: appendAs(v, std::uint16_t(x)); break;
      case 4: appendAs(v, std::uint32_t(x)); break;
      default: appendAs(v, x); break;
    }
  }
}
}  // namespace

Tensor parseTensorProto(std::string_view message, std::string name, const std::string& source) {
  Tensor t;
  t.name = std::move(name);
  const std::string where = source + ": " + t.name + " TensorProto";
  std::string_view content;
  bool has_content = false;
  std::vector<WireField> typed;
  WireReader reader(message, where);
  WireField f;
  while (reader.next(f)) {
    if (f.number == 1) t.dtype = DataType(int(f.value));
    else if (f.number == 2) t.shape = parseTensorShape(f.bytes, where);
    else if (f.number == 4) { content = f.bytes; has_content = true; }
    else if (f.number == 8) t.strings.emplace_back(f.bytes);  // string_val
    else if (f.number > 4) typed.push_back(f);
  }
  if (t.dtype == DataType::String) {
    // Splat rule as for numbers: the last string repeats.
    const std::size_t n = std::size_t(t.elements());
    if (t.strings.size() > n)
      throw InputError(source, t.name, "at most " + std::to_string(n) + " strings, found " +
                                           std::to_string(t.strings.size()));
    const std::string last = t.strings.empty() ? std::string() : t.strings.back();
    t.strings.resize(n, last);
    t.has_values = true;
    return t;
  }
  const std::size_t size = dataTypeSize(t.dtype);
  const std::size_t n = std::size_t(t.elements());
  const std::uint32_t value_field = valueField(t.dtype);
  if (size == 0 || (!has_content && value_field == 0)) return t;  // listed, values not read
  if (has_content) {
    if (content.size() != n * size)
      throw InputError(source, t.name,
                       "tensor_content of " + std::to_string(n * size) + " bytes for " +
                           dataTypeName(t.dtype) + shapeText(t.shape) + ", found " +
                           std::to_string(content.size()));
    t.data = std::string(content);
  } else {
    TypedValues v;
    for (const auto& field : typed)
      if (field.number == value_field) appendTypedField(field, t.dtype, v, where);
    if (v.count > n)
      throw InputError(source, t.name, "at most " + std::to_string(n) + " values, found " +
                                           std::to_string(v.count));
    // Splat: the last value repeats; no value at all means zeros.
    const std::string last = v.count ? v.bytes.substr(v.bytes.size() - size) : std::string(size, '\0');
    t.data = std::move(v.bytes);
    while (t.data.size() < n * size) t.data += last;
  }
  t.has_values = true;
  return t;
}

}  // namespace cnnsvo::tf
