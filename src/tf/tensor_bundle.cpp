#include "cnnsvo/tf/tensor_bundle.hpp"

#include <cstdio>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <iterator>

#include "cnnsvo/error.hpp"
#include "file_bytes.hpp"
#include "cnnsvo/tf/crc32c.hpp"
#include "cnnsvo/tf/leveldb_table.hpp"
#include "cnnsvo/tf/protobuf_wire.hpp"

namespace cnnsvo::tf {

namespace {
BundleEntry parseEntry(const std::string& name, std::string_view value, const std::string& src) {
  BundleEntry e;
  e.name = name;
  const std::string where = src + ": entry " + name;
  WireReader reader(value, where);
  WireField f;
  while (reader.next(f)) {
    switch (f.number) {
      case 1: e.dtype = DataType(int(f.value)); break;
      case 2: e.shape = parseTensorShape(f.bytes, where); break;
      case 3:
        if (f.value > 99999) throw InputError(where, "shard_id", "at most 99999, found " + std::to_string(f.value));
        e.shard_id = int(f.value);
        break;
      case 4: e.offset = f.value; break;
      case 5: e.size = f.value; break;
      case 6:
        expectWireType(f, WireType::Fixed32, where);
        e.masked_crc32c = std::uint32_t(f.value);
        break;
      case 7: e.sliced = true; break;
      default: break;
    }
  }
  return e;
}
// A string tensor's bytes: the lengths as varints, a masked CRC-32C of the lengths, then the
// strings. The entry's CRC covers each length as a little-endian uint32 (uint64 beyond 4 GiB),
// the 4 bytes of the length checksum and the string bytes; both are checked.
std::vector<std::string> decodeStrings(std::string_view bytes, std::size_t count, const BundleEntry& e,
                                       const std::string& path) {
  const std::string where = path + ": " + e.name;
  if (count > bytes.size())  // each length takes at least one varint byte
    throw InputError(path, e.name, std::to_string(count) + " string lengths within the entry's " +
                                       std::to_string(bytes.size()) + " bytes");
  std::size_t pos = 0;
  std::vector<std::uint64_t> lengths(count);
  std::uint32_t crc = 0;
  for (auto& length : lengths) {
    length = readVarint(bytes, pos, where);
    if (length <= 0xffffffffull) {
      const std::uint32_t l32 = std::uint32_t(length);
      crc = crc32cExtend(crc, std::string_view(reinterpret_cast<const char*>(&l32), 4));
    } else {
      crc = crc32cExtend(crc, std::string_view(reinterpret_cast<const char*>(&length), 8));
    }
  }
  if (bytes.size() - pos < 4) throw InputError(path, e.name, "the string lengths' checksum (truncated)");
  std::uint32_t length_checksum = 0;
  std::memcpy(&length_checksum, bytes.data() + pos, 4);
  if (unmaskCrc(length_checksum) != crc)
    throw InputError(path, e.name, "string lengths whose CRC-32C matches their checksum (corrupt shard)");
  crc = crc32cExtend(crc, bytes.substr(pos, 4));
  pos += 4;
  std::vector<std::string> out;
  out.reserve(count);
  for (const auto length : lengths) {
    if (length > bytes.size() - pos)
      throw InputError(path, e.name, "strings within the entry's " + std::to_string(bytes.size()) + " bytes");
    out.emplace_back(bytes.substr(pos, length));
    crc = crc32cExtend(crc, out.back());
    pos += length;
  }
  if (crc != unmaskCrc(e.masked_crc32c))
    throw InputError(path, e.name, "bytes whose CRC-32C matches the index (corrupt shard)");
  return out;
}
}  // namespace

bool isTensorBundlePrefix(const std::string& path) {
  return std::filesystem::is_regular_file(path + ".index");
}

TensorBundle::TensorBundle(std::string prefix) : prefix_(std::move(prefix)) {
  const std::string index_path = prefix_ + ".index";
  const std::string file = detail::readFileBytes(index_path);
  bool has_header = false;
  for (const auto& [key, value] : readLeveldbTable(file, index_path)) {
    if (key.empty()) {  // the BundleHeaderProto
      has_header = true;
      WireReader reader(value, index_path + ": BundleHeaderProto");
      WireField f;
      while (reader.next(f)) {
        if (f.number == 1) num_shards_ = f.value > 99999 ? -1 : int(f.value);
        if (f.number == 2 && f.value != 0)
          throw InputError(index_path, "endianness", "a little-endian bundle (LITTLE = 0)");
      }
      if (num_shards_ < 1)
        throw InputError(index_path, "num_shards", "1 to 99999 (five digits in the shard names)");
      continue;
    }
    entries_.push_back(parseEntry(key, value, index_path));
    if (entries_.back().shard_id < 0 || entries_.back().shard_id >= num_shards_)
      throw InputError(index_path, key, "a shard id below num_shards " + std::to_string(num_shards_));
  }
  if (!has_header) throw InputError(index_path, "BundleHeaderProto", "the header entry (key \"\")");
}

std::string TensorBundle::shardPath(int shard_id) const {
  char suffix[40];
  std::snprintf(suffix, sizeof suffix, ".data-%05d-of-%05d", shard_id, num_shards_);
  return prefix_ + suffix;
}

Tensor TensorBundle::read(const BundleEntry& e) const {
  Tensor t;
  t.name = e.name;
  t.dtype = e.dtype;
  t.shape = e.shape;
  const std::size_t element_size = dataTypeSize(e.dtype);
  const bool strings = e.dtype == DataType::String;
  if (e.sliced || (element_size == 0 && !strings)) return t;  // listed; not plain bytes
  const std::string path = shardPath(e.shard_id);
  if (!strings && e.size != std::uint64_t(t.elements()) * element_size)
    throw InputError(prefix_ + ".index", e.name,
                     std::to_string(t.elements() * element_size) + " bytes for " +
                         dataTypeName(e.dtype) + shapeText(e.shape) + ", the entry says " +
                         std::to_string(e.size));
  refuseFolder(path, e.name, "a readable data shard");
  std::ifstream in(path, std::ios::binary);
  if (!in) throw InputError(path, e.name, "a readable data shard");
  in.seekg(0, std::ios::end);
  const auto shard_size = std::uint64_t(in.tellg());
  if (e.offset > shard_size || e.size > shard_size - e.offset)
    throw InputError(path, e.name,
                     "bytes " + std::to_string(e.offset) + ".." + std::to_string(e.offset + e.size) +
                         " within the shard of " + std::to_string(shard_size) + " bytes (truncated?)");
  t.data.resize(e.size);
  in.seekg(std::streamoff(e.offset));
  in.read(t.data.data(), std::streamsize(e.size));
  if (!in) throw InputError(path, e.name, "a readable data shard (read failed)");
  if (strings) {
    t.strings = decodeStrings(t.data, std::size_t(t.elements()), e, path);
    t.data.clear();
  } else if (crc32c(t.data) != unmaskCrc(e.masked_crc32c)) {
    throw InputError(path, e.name, "bytes whose CRC-32C matches the index (corrupt shard)");
  }
  t.has_values = true;
  return t;
}

}  // namespace cnnsvo::tf
