#include "cnnsvo/tf/crc32c.hpp"

#include <array>

namespace cnnsvo::tf {

namespace {
// Byte-at-a-time table of the reflected Castagnoli polynomial 0x82F63B78. Checkpoints are read
// once; at about 400 MB/s this is not the bottleneck next to the disk.
constexpr std::array<std::uint32_t, 256> makeTable() {
  std::array<std::uint32_t, 256> table{};
  for (std::uint32_t i = 0; i < 256; ++i) {
    std::uint32_t c = i;
    for (int k = 0; k < 8; ++k) c = (c & 1) ? (c >> 1) ^ 0x82F63B78u : c >> 1;
    table[i] = c;
  }
  return table;
}
constexpr auto kTable = makeTable();
}  // namespace

std::uint32_t crc32cExtend(std::uint32_t crc, std::string_view data) {
  std::uint32_t c = ~crc;
  for (const char ch : data) c = kTable[(c ^ static_cast<std::uint8_t>(ch)) & 0xff] ^ (c >> 8);
  return ~c;
}

}  // namespace cnnsvo::tf
