#pragma once
// Reader of a LevelDB-format table (an "SSTable"), the container of TensorFlow's .index files
// (https://github.com/google/leveldb/blob/main/doc/table_format.md):
//   data blocks | meta blocks | metaindex block | index block | footer (48 bytes)
// Each block: entries (varint shared key length, varint unshared length, varint value length,
// unshared key bytes, value), then uint32 restart offsets and their count; a 5-byte trailer
// follows it (compression type 0 = none, 1 = Snappy; masked CRC-32C of the block and the type
// byte). The footer holds the metaindex and index block handles (varint offset and size),
// padding, and the magic 0xdb4775248b80fb57. The index maps a key >= each data block's last
// key to that block's handle.
#include <string>
#include <string_view>
#include <utility>
#include <vector>

namespace cnnsvo::tf {

using TableEntries = std::vector<std::pair<std::string, std::string>>;  // key, value

// Every entry of the table in `file` (the whole file's bytes), in key order. Verifies the
// magic, every block's CRC, the restart points and that keys strictly increase; throws
// InputError naming `source` and the block at fault.
TableEntries readLeveldbTable(std::string_view file, const std::string& source);

// The entries of one uncompressed block (exposed for tests of prefix compression).
TableEntries parseTableBlock(std::string_view block, const std::string& source);

constexpr unsigned long long kTableMagic = 0xdb4775248b80fb57ull;
constexpr std::size_t kTableFooterSize = 48;
constexpr std::size_t kBlockTrailerSize = 5;

}  // namespace cnnsvo::tf
