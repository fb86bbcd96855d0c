#include "cnnsvo/tf/leveldb_table.hpp"

#include <cstdint>

#include "cnnsvo/error.hpp"
#include "cnnsvo/tf/crc32c.hpp"
#include "cnnsvo/tf/protobuf_wire.hpp"
#include "cnnsvo/tf/snappy.hpp"

namespace cnnsvo::tf {

namespace {
std::uint32_t fixed32At(std::string_view data, std::size_t pos) {
  std::uint32_t v = 0;
  for (int i = 0; i < 4; ++i) v |= std::uint32_t(static_cast<std::uint8_t>(data[pos + i])) << (8 * i);
  return v;
}

struct BlockHandle {
  std::uint64_t offset = 0, size = 0;
};

BlockHandle readHandle(std::string_view data, std::size_t& pos, const std::string& source) {
  BlockHandle h;
  h.offset = readVarint(data, pos, source);
  h.size = readVarint(data, pos, source);
  return h;
}

std::string blockName(const char* kind, const BlockHandle& h) {
  return std::string(kind) + " block at " + std::to_string(h.offset);
}

// The block's contents, checked against its trailer's CRC and decompressed.
std::string readBlock(std::string_view file, const BlockHandle& h, const char* kind,
                      const std::string& source) {
  const std::string where = blockName(kind, h);
  if (h.offset > file.size() || h.size > file.size() - h.offset ||
      file.size() - h.offset - h.size < kBlockTrailerSize)  // no sum that can wrap
    throw InputError(source, where,
                     std::to_string(h.size) + " bytes and a trailer within the file of " +
                         std::to_string(file.size()) + " bytes (truncated?)");
  const std::string_view contents = file.substr(h.offset, h.size);
  const auto type = static_cast<std::uint8_t>(file[h.offset + h.size]);
  const std::uint32_t stored = unmaskCrc(fixed32At(file, h.offset + h.size + 1));
  const std::uint32_t actual = crc32c(file.substr(h.offset, h.size + 1));  // contents + type
  if (stored != actual)
    throw InputError(source, where, "a block whose CRC-32C matches its trailer (corrupt file)");
  if (type == 0) return std::string(contents);
  if (type == 1) return snappyDecompress(contents, source + ": " + where);
  throw InputError(source, where,
                   "compression type 0 (none) or 1 (Snappy), found " + std::to_string(type));
}
}  // namespace

TableEntries parseTableBlock(std::string_view block, const std::string& source) {
  if (block.size() < 4) throw InputError(source, "block", "at least the restart count");
  const std::uint32_t restarts = fixed32At(block, block.size() - 4);
  if (restarts == 0 || (std::uint64_t(restarts) + 1) * 4 > block.size())
    throw InputError(source, "block restarts",
                     "1 to " + std::to_string(block.size() / 4 - 1) + " restart points, found " +
                         std::to_string(restarts));
  const std::size_t entries_end = block.size() - (std::size_t(restarts) + 1) * 4;
  // Restart points are where a key is stored whole: collect them to check each entry there.
  std::vector<std::uint32_t> restart_offsets(restarts);
  for (std::uint32_t i = 0; i < restarts; ++i)
    restart_offsets[i] = fixed32At(block, entries_end + 4 * i);

  TableEntries entries;
  std::string key;
  std::size_t pos = 0, next_restart = 0;
  while (pos < entries_end) {
    const bool at_restart = next_restart < restarts && restart_offsets[next_restart] == pos;
    if (at_restart) ++next_restart;
    const std::string_view region = block.substr(0, entries_end);
    const std::uint64_t shared = readVarint(region, pos, source);
    const std::uint64_t unshared = readVarint(region, pos, source);
    const std::uint64_t value_size = readVarint(region, pos, source);
    if (shared > key.size() || (at_restart && shared != 0))
      throw InputError(source, "block entry at " + std::to_string(pos),
                       at_restart ? "a whole key at a restart point"
                                  : "a shared prefix no longer than the previous key");
    if (unshared > entries_end - pos || value_size > entries_end - pos - unshared)
      throw InputError(source, "block entry at " + std::to_string(pos),
                       "key and value within the block");
    key.resize(shared);
    key.append(block.substr(pos, unshared));
    pos += unshared;
    entries.emplace_back(key, std::string(block.substr(pos, value_size)));
    pos += value_size;
  }
  if (next_restart != restarts)
    throw InputError(source, "block restarts", "every restart offset at the start of an entry");
  return entries;
}

TableEntries readLeveldbTable(std::string_view file, const std::string& source) {
  if (file.size() < kTableFooterSize)
    throw InputError(source, "footer", "a LevelDB table of at least 48 bytes, found " +
                                           std::to_string(file.size()));
  const std::string_view footer = file.substr(file.size() - kTableFooterSize);
  const std::uint64_t magic =
      std::uint64_t(fixed32At(footer, 40)) | (std::uint64_t(fixed32At(footer, 44)) << 32);
  if (magic != kTableMagic)
    throw InputError(source, "footer magic",
                     "0xdb4775248b80fb57 (a LevelDB table: a TensorFlow .index file)");
  std::size_t pos = 0;
  const std::string_view handles = footer.substr(0, 40);
  readHandle(handles, pos, source + ": footer");  // metaindex: TensorFlow writes no meta blocks
  const BlockHandle index_handle = readHandle(handles, pos, source + ": footer");

  const std::string index = readBlock(file, index_handle, "index", source);
  TableEntries entries;
  for (const auto& [separator, handle_bytes] : parseTableBlock(index, source + ": index block")) {
    std::size_t hp = 0;
    const BlockHandle h = readHandle(handle_bytes, hp, source + ": index entry " + separator);
    const std::string block = readBlock(file, h, "data", source);
    for (auto& entry : parseTableBlock(block, source + ": " + blockName("data", h))) {
      if (!entries.empty() && !(entries.back().first < entry.first))
        throw InputError(source, "key " + entry.first, "keys in strictly increasing order");
      if (entry.first > separator)
        throw InputError(source, "key " + entry.first,
                         "a key not above its index separator " + separator);
      entries.push_back(std::move(entry));
    }
  }
  return entries;
}

}  // namespace cnnsvo::tf
