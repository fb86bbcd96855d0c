#include "cnnsvo/tf/snappy.hpp"

#include <cstdint>

#include "cnnsvo/error.hpp"
#include "cnnsvo/tf/protobuf_wire.hpp"

namespace cnnsvo::tf {

namespace {
// Little-endian unsigned integer of `n` bytes at `pos`, advancing it.
std::uint32_t readLittleEndian(std::string_view in, std::size_t& pos, int n,
                               const std::string& source) {
  if (in.size() - pos < std::size_t(n))
    throw InputError(source, "snappy stream", "a complete element (stream ends)");
  std::uint32_t v = 0;
  for (int i = 0; i < n; ++i) v |= std::uint32_t(static_cast<std::uint8_t>(in[pos + i])) << (8 * i);
  pos += n;
  return v;
}

// A literal: its length is in the tag (up to 60) or in the 1-4 bytes after it.
void appendLiteral(std::uint8_t tag, std::string_view in, std::size_t& pos, std::string& out,
                   const std::string& source) {
  const std::size_t code = tag >> 2;
  const std::size_t n =
      code < 60 ? code + 1 : std::size_t(readLittleEndian(in, pos, int(code - 59), source)) + 1;
  if (in.size() - pos < n)
    throw InputError(source, "snappy literal", std::to_string(n) + " bytes (stream ends)");
  out.append(in.substr(pos, n));
  pos += n;
}

// A back-reference with a 1-, 2- or 4-byte offset (tag types 1, 2, 3).
void appendCopy(std::uint8_t tag, std::string_view in, std::size_t& pos, std::string& out,
                const std::string& source) {
  std::size_t length = 0, offset = 0;
  if ((tag & 3) == 1) {
    length = ((tag >> 2) & 7) + 4;
    offset = (std::size_t(tag >> 5) << 8) | readLittleEndian(in, pos, 1, source);
  } else {
    length = (tag >> 2) + 1;
    offset = readLittleEndian(in, pos, (tag & 3) == 2 ? 2 : 4, source);
  }
  if (offset == 0 || offset > out.size())
    throw InputError(source, "snappy copy", "an offset within the " + std::to_string(out.size()) +
                                                " bytes written, found " + std::to_string(offset));
  // Byte by byte: a copy may overlap its own output (offset < length repeats a pattern).
  const std::size_t from = out.size() - offset;
  for (std::size_t i = 0; i < length; ++i) out.push_back(out[from + i]);
}
}  // namespace

std::string snappyDecompress(std::string_view in, const std::string& source) {
  std::size_t pos = 0;
  const std::uint64_t length = readVarint(in, pos, source);
  // An element expands at most 64 bytes per input byte: a larger claim is corruption, not a
  // reason to allocate.
  if (length > 64 * std::uint64_t(in.size()) + 64)
    throw InputError(source, "snappy length",
                     "at most 64 x the compressed size, found " + std::to_string(length));
  std::string out;
  out.reserve(length);
  while (pos < in.size()) {
    const auto tag = static_cast<std::uint8_t>(in[pos++]);
    if ((tag & 3) == 0)
      appendLiteral(tag, in, pos, out, source);
    else
      appendCopy(tag, in, pos, out, source);
    if (out.size() > length)
      throw InputError(source, "snappy length",
                       std::to_string(length) + " bytes, the stream decodes to more");
  }
  if (out.size() != length)
    throw InputError(source, "snappy length",
                     std::to_string(length) + " bytes, decoded " + std::to_string(out.size()));
  return out;
}

}  // namespace cnnsvo::tf
