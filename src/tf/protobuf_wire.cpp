#include "cnnsvo/tf/protobuf_wire.hpp"

#include <bit>
#include <cstring>

#include "cnnsvo/error.hpp"

namespace cnnsvo::tf {

// Packed fixed-width arrays are copied as they are: the wire format is little endian.
static_assert(std::endian::native == std::endian::little);

namespace {
std::string fieldName(std::uint32_t number) { return "field " + std::to_string(number); }

const char* wireTypeName(WireType t) {
  switch (t) {
    case WireType::Varint: return "varint";
    case WireType::Fixed64: return "64-bit";
    case WireType::Bytes: return "length-delimited";
    case WireType::Fixed32: return "32-bit";
  }
  return "?";
}
}  // namespace

std::uint64_t readVarint(std::string_view data, std::size_t& pos, const std::string& source) {
  std::uint64_t value = 0;
  for (int shift = 0; shift < 70; shift += 7) {
    if (pos >= data.size()) throw InputError(source, "varint", "a complete varint (data ends)");
    const auto byte = static_cast<std::uint8_t>(data[pos++]);
    value |= std::uint64_t(byte & 0x7f) << shift;
    if (!(byte & 0x80)) return value;
  }
  throw InputError(source, "varint", "a varint of at most 10 bytes");
}

WireReader::WireReader(std::string_view message, std::string source)
    : data_(message), source_(std::move(source)) {}

std::uint64_t WireReader::readVarint(const char* what) {
  try {
    return tf::readVarint(data_, pos_, source_);
  } catch (const InputError&) {
    throw InputError(source_, what, "a complete varint (message ends)");
  }
}

namespace {
constexpr std::uint64_t kMaxFieldNumber = (std::uint64_t(1) << 29) - 1;  // protobuf's limit
}  // namespace

bool WireReader::next(WireField& field) {
  if (pos_ >= data_.size()) return false;
  const std::uint64_t key = readVarint("field key");
  if ((key >> 3) == 0 || (key >> 3) > kMaxFieldNumber)  // not truncated into a valid one
    throw InputError(source_, "field key", "a field number from 1 to 2^29 - 1");
  field.number = std::uint32_t(key >> 3);
  const auto type = std::uint32_t(key & 7);
  const std::string name = fieldName(field.number);
  auto need = [&](std::uint64_t n) {
    if (n > data_.size() - pos_)
      throw InputError(source_, name,
                       std::to_string(n) + " more bytes, the message has " +
                           std::to_string(data_.size() - pos_));
  };
  field.bytes = {};
  field.value = 0;
  switch (type) {
    case 0:
      field.type = WireType::Varint;
      field.value = readVarint(name.c_str());
      break;
    case 1:
      field.type = WireType::Fixed64;
      need(8);
      for (int i = 0; i < 8; ++i)
        field.value |= std::uint64_t(static_cast<std::uint8_t>(data_[pos_ + i])) << (8 * i);
      pos_ += 8;
      break;
    case 2: {
      field.type = WireType::Bytes;
      const std::uint64_t length = readVarint(name.c_str());
      need(length);
      field.bytes = data_.substr(pos_, length);
      pos_ += length;
      break;
    }
    case 5:
      field.type = WireType::Fixed32;
      need(4);
      for (int i = 0; i < 4; ++i)
        field.value |= std::uint64_t(static_cast<std::uint8_t>(data_[pos_ + i])) << (8 * i);
      pos_ += 4;
      break;
    default:
      throw InputError(source_, name,
                       "wire type 0, 1, 2 or 5, found " + std::to_string(type) +
                           " (not a protobuf message, or a corrupt one)");
  }
  return true;
}

void expectWireType(const WireField& field, WireType type, const std::string& source) {
  if (field.type != type)
    throw InputError(source, fieldName(field.number),
                     std::string("a ") + wireTypeName(type) + " field, found a " +
                         wireTypeName(field.type) + " one");
}

void appendVarints(const WireField& field, std::vector<std::uint64_t>& out,
                   const std::string& source) {
  if (field.type == WireType::Varint) {
    out.push_back(field.value);
    return;
  }
  expectWireType(field, WireType::Bytes, source);
  std::size_t pos = 0;
  while (pos < field.bytes.size()) out.push_back(readVarint(field.bytes, pos, source));
}

namespace {
template <typename T>
void appendFixed(const WireField& field, std::vector<T>& out, const std::string& source,
                 WireType single) {
  if (field.type == single) {
    out.push_back(T(field.value));
    return;
  }
  expectWireType(field, WireType::Bytes, source);
  if (field.bytes.size() % sizeof(T) != 0)
    throw InputError(source, fieldName(field.number),
                     "a packed array of " + std::to_string(sizeof(T)) + "-byte values, found " +
                         std::to_string(field.bytes.size()) + " bytes");
  const std::size_t n = field.bytes.size() / sizeof(T);
  const std::size_t start = out.size();
  out.resize(start + n);
  std::memcpy(out.data() + start, field.bytes.data(), field.bytes.size());  // little endian
}
}  // namespace

void appendFixed32(const WireField& field, std::vector<std::uint32_t>& out,
                   const std::string& source) {
  appendFixed(field, out, source, WireType::Fixed32);
}

void appendFixed64(const WireField& field, std::vector<std::uint64_t>& out,
                   const std::string& source) {
  appendFixed(field, out, source, WireType::Fixed64);
}

}  // namespace cnnsvo::tf
