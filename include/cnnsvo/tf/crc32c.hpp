#pragma once
// CRC-32C (Castagnoli), the checksum of LevelDB blocks and of TensorFlow's tensor bundles, and
// the "masked" form they store (rotate right by 15 and add a constant, so that a CRC of data
// that itself contains CRCs is not degenerate).
#include <cstdint>
#include <string_view>

namespace cnnsvo::tf {

// CRC-32C of `data`, continuing from `crc` (the CRC of the preceding bytes; 0 to start).
std::uint32_t crc32cExtend(std::uint32_t crc, std::string_view data);
inline std::uint32_t crc32c(std::string_view data) { return crc32cExtend(0, data); }

constexpr std::uint32_t kCrcMaskDelta = 0xa282ead8u;
constexpr std::uint32_t maskCrc(std::uint32_t crc) {
  return ((crc >> 15) | (crc << 17)) + kCrcMaskDelta;
}
constexpr std::uint32_t unmaskCrc(std::uint32_t masked) {
  const std::uint32_t rot = masked - kCrcMaskDelta;
  return (rot >> 17) | (rot << 15);
}

}  // namespace cnnsvo::tf
