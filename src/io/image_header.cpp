#include "cnnsvo/io/image_header.hpp"

#include <algorithm>
#include <cctype>
#include <cstdlib>

namespace cnnsvo::io {

namespace {
using Bytes = std::vector<unsigned char>;

std::uint32_t bigEndian16(const unsigned char* p) { return (std::uint32_t(p[0]) << 8) | p[1]; }
std::uint32_t bigEndian32(const unsigned char* p) { return (bigEndian16(p) << 16) | bigEndian16(p + 2); }
std::uint32_t littleEndian16(const unsigned char* p) { return std::uint32_t(p[0]) | (std::uint32_t(p[1]) << 8); }
std::uint32_t littleEndian32(const unsigned char* p) { return littleEndian16(p) | (littleEndian16(p + 2) << 16); }

bool startsWith(const Bytes& b, std::initializer_list<unsigned char> prefix) {
  return b.size() >= prefix.size() && std::equal(prefix.begin(), prefix.end(), b.begin());
}

// PNG: the 8-byte signature, then the IHDR chunk (length, "IHDR", width, height, ...).
std::optional<ImageHeaderSize> pngSize(const Bytes& b) {
  if (b.size() < 24 || !std::equal(b.begin() + 12, b.begin() + 16, "IHDR")) return std::nullopt;
  return ImageHeaderSize{bigEndian32(&b[16]), bigEndian32(&b[20])};
}

// JPEG (ITU T.81 B.1): segments after SOI, each a marker 0xFF xx (any number of 0xFF fill bytes
// before xx) and, but for the standalone markers, a big-endian length that counts itself. A
// start-of-frame segment (SOF0-SOF15 but DHT C4, JPG C8, DAC CC) holds precision, height, width.
// Stray bytes between segments, and 0xFF 0x00, are skipped, as libjpeg's next_marker does (it
// decodes such a file with a warning), so the size is read wherever libjpeg would read it.
std::optional<ImageHeaderSize> jpegSize(const Bytes& b) {
  size_t at = 2;
  while (at + 1 < b.size()) {
    if (b[at] != 0xFF) {
      ++at;
      continue;
    }
    while (at + 1 < b.size() && b[at + 1] == 0xFF) ++at;  // fill bytes
    if (at + 1 >= b.size()) return std::nullopt;
    const unsigned char marker = b[at + 1];
    at += 2;
    if (marker == 0x00) continue;  // a stuffed 0xFF: not a marker
    if (marker == 0x01 || (marker >= 0xD0 && marker <= 0xD7)) continue;  // TEM, RSTn: no length
    if (marker == 0xD9 || marker == 0xDA || at + 2 > b.size()) return std::nullopt;  // EOI, SOS: no frame header before the scan
    const size_t length = bigEndian16(&b[at]);
    const bool frame = marker >= 0xC0 && marker <= 0xCF && marker != 0xC4 && marker != 0xC8 && marker != 0xCC;
    if (frame) {
      if (length < 7 || at + 7 > b.size()) return std::nullopt;
      return ImageHeaderSize{bigEndian16(&b[at + 5]), bigEndian16(&b[at + 3])};
    }
    if (length < 2) return std::nullopt;
    at += length;
  }
  return std::nullopt;
}

// PNM (Netpbm): "P1" .. "P6", then width and height as decimal text, separated by whitespace
// and "#" comments that run to the end of the line.
std::optional<ImageHeaderSize> pnmSize(const Bytes& b) {
  size_t at = 2;
  auto number = [&]() -> std::optional<std::uint32_t> {
    for (;;) {
      while (at < b.size() && std::isspace(b[at])) ++at;
      if (at < b.size() && b[at] == '#') {
        while (at < b.size() && b[at] != '\n' && b[at] != '\r') ++at;
        continue;
      }
      break;
    }
    std::uint64_t value = 0;
    const size_t first = at;
    while (at < b.size() && std::isdigit(b[at]) && value <= 0xFFFFFFFFull) value = 10 * value + (b[at++] - '0');
    if (at == first || value > 0xFFFFFFFFull) return std::nullopt;
    return std::uint32_t(value);
  };
  const auto width = number();
  const auto height = width ? number() : std::nullopt;
  if (!height) return std::nullopt;
  return ImageHeaderSize{*width, *height};
}

// BMP: "BM", a 14-byte file header, then the info header: its size, then width and height as
// 16-bit (the old 12-byte core header) or 32-bit signed values (negative height: top-down rows).
std::optional<ImageHeaderSize> bmpSize(const Bytes& b) {
  if (b.size() < 18) return std::nullopt;
  const std::uint32_t info = littleEndian32(&b[14]);
  if (info == 12 && b.size() >= 22) return ImageHeaderSize{littleEndian16(&b[18]), littleEndian16(&b[20])};
  if (info < 40 || b.size() < 26) return std::nullopt;
  const auto magnitude = [](std::uint32_t v) { return std::uint32_t(std::llabs(std::int64_t(std::int32_t(v)))); };
  return ImageHeaderSize{magnitude(littleEndian32(&b[18])), magnitude(littleEndian32(&b[22]))};
}
}  // namespace

bool isPng(const Bytes& b) { return startsWith(b, {0x89, 'P', 'N', 'G', '\r', '\n', 0x1a, '\n'}); }

std::optional<ImageHeaderSize> imageHeaderSize(const Bytes& b) {
  if (isPng(b)) return pngSize(b);
  if (startsWith(b, {0xFF, 0xD8})) return jpegSize(b);
  if (b.size() >= 3 && b[0] == 'P' && b[1] >= '1' && b[1] <= '6' && std::isspace(b[2])) return pnmSize(b);
  if (startsWith(b, {'B', 'M'})) return bmpSize(b);
  return std::nullopt;
}

}  // namespace cnnsvo::io
