#pragma once
// A TensorFlow tensor as read from a checkpoint or a graph: name, dtype (TensorFlow's DataType
// numbers, tensorflow/core/framework/types.proto), shape, and the values as little-endian bytes
// in row-major order (TensorFlow's own layout). The parsers of TensorShapeProto and TensorProto
// live here too: both the tensor bundle and the GraphDef use them.
#include <cstdint>
#include <string>
#include <string_view>
#include <vector>

namespace cnnsvo::tf {

enum class DataType : int {
  Invalid = 0, Float = 1, Double = 2, Int32 = 3, UInt8 = 4, Int16 = 5, Int8 = 6, String = 7,
  Complex64 = 8, Int64 = 9, Bool = 10, QInt8 = 11, QUInt8 = 12, QInt32 = 13, BFloat16 = 14,
  QInt16 = 15, QUInt16 = 16, UInt16 = 17, Complex128 = 18, Half = 19, Resource = 20,
  Variant = 21, UInt32 = 22, UInt64 = 23
};

// "float", "int64", ... as TensorFlow prints them; "dtype N" for numbers it does not know.
std::string dataTypeName(DataType dtype);
// Bytes per element of a fixed-size type; 0 for string, resource, variant and unknown types.
std::size_t dataTypeSize(DataType dtype);

struct Tensor {
  std::string name;
  DataType dtype = DataType::Invalid;
  std::vector<std::int64_t> shape;  // empty: a scalar
  std::string data;                 // little-endian values; empty when not read (or strings)
  std::vector<std::string> strings; // a string tensor's elements (row-major)
  bool has_values = false;          // data (or strings) holds every element's value

  std::int64_t elements() const;    // product of the shape (1 for a scalar)
  // The values converted to float: float, half, bfloat16 and double; InputError(source,
  // name, ...) for any other dtype or a missing value.
  std::vector<float> floats(const std::string& source) const;
};

// "[3,3,64,128]"; "[]" for a scalar.
std::string shapeText(const std::vector<std::int64_t>& shape);

// TensorShapeProto {repeated Dim dim = 2 {int64 size = 1; string name = 2}; bool unknown_rank = 3}.
// Throws InputError for an unknown rank or a negative (unknown) dimension.
// The most elements a tensor may have here (1 GiB of floats); a larger shape is an InputError.
inline constexpr std::int64_t kMaxTensorElements = std::int64_t(1) << 28;
std::vector<std::int64_t> parseTensorShape(std::string_view message, const std::string& source);

// TensorProto {dtype = 1, tensor_shape = 2, tensor_content = 4, float_val = 5, double_val = 6,
// int_val = 7, string_val = 8, int64_val = 10, bool_val = 11, half_val = 13, uint32_val = 16,
// uint64_val = 17}: the values come as raw bytes in tensor_content or in the typed field, where
// fewer values than elements mean the last one repeats (TensorFlow's rule for splat constants).
Tensor parseTensorProto(std::string_view message, std::string name, const std::string& source);

}  // namespace cnnsvo::tf
