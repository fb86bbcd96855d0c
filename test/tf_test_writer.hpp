#pragma once
// Writers of TensorFlow's file formats for tests: protobuf fields, LevelDB tables (with a small
// block size and restart interval so that multi-block tables, prefix compression and restarts
// all occur), tensor bundles over several shards, and GraphDefs of Const nodes. They follow the
// format descriptions, not the reader's code, and are checked against the real TensorFlow
// files in ../shared/data/tf by the tests that use them.
#include <algorithm>
#include <cstdint>
#include <cstdio>
#include <fstream>
#include <optional>
#include <string>
#include <vector>

#include "cnnsvo/tf/crc32c.hpp"
#include "cnnsvo/tf/tensor.hpp"

namespace cnnsvo::tf::testing {

inline void putVarint(std::string& out, std::uint64_t v) {
  while (v >= 0x80) {
    out.push_back(char(v | 0x80));
    v >>= 7;
  }
  out.push_back(char(v));
}

inline void putFixed32(std::string& out, std::uint32_t v) {
  for (int i = 0; i < 4; ++i) out.push_back(char((v >> (8 * i)) & 0xff));
}

inline void putFixed64(std::string& out, std::uint64_t v) {
  for (int i = 0; i < 8; ++i) out.push_back(char((v >> (8 * i)) & 0xff));
}

// Protobuf fields: key = number << 3 | wire type.
inline void fieldVarint(std::string& out, int number, std::uint64_t v) {
  putVarint(out, std::uint64_t(number) << 3);
  putVarint(out, v);
}
inline void fieldBytes(std::string& out, int number, const std::string& bytes) {
  putVarint(out, (std::uint64_t(number) << 3) | 2);
  putVarint(out, bytes.size());
  out += bytes;
}
inline void fieldFixed32(std::string& out, int number, std::uint32_t v) {
  putVarint(out, (std::uint64_t(number) << 3) | 5);
  putFixed32(out, v);
}

inline std::string tensorShapeProto(const std::vector<std::int64_t>& shape) {
  std::string s;
  for (auto d : shape) {
    std::string dim;
    fieldVarint(dim, 1, std::uint64_t(d));
    fieldBytes(s, 2, dim);
  }
  return s;
}

// Snappy with literals only (valid Snappy: a decoder must accept it); the real file
// saved_model_half_plus_two_cpu exercises back-references.
inline std::string snappyLiterals(const std::string& data) {
  std::string out;
  putVarint(out, data.size());
  for (std::size_t pos = 0; pos < data.size(); pos += 65536) {
    const std::size_t n = std::min<std::size_t>(65536, data.size() - pos);
    if (n <= 60) {
      out.push_back(char((n - 1) << 2));
    } else {  // length - 1 in two bytes after tag 61 << 2
      out.push_back(char(61 << 2));
      out.push_back(char((n - 1) & 0xff));
      out.push_back(char(((n - 1) >> 8) & 0xff));
    }
    out.append(data, pos, n);
  }
  return out;
}

// LevelDB table: sorted key/value pairs in blocks of about `block_size` bytes, a restart point
// every `restart_interval` entries.
class TableWriter {
 public:
  TableWriter(std::size_t block_size, int restart_interval, bool snappy)
      : block_size_(block_size), restart_interval_(restart_interval), snappy_(snappy) {}

  void add(const std::string& key, const std::string& value) {
    std::size_t shared = 0;
    if (entries_in_block_ % restart_interval_ == 0) {
      restarts_.push_back(std::uint32_t(block_.size()));
    } else {
      while (shared < key.size() && shared < last_key_.size() && key[shared] == last_key_[shared])
        ++shared;
    }
    putVarint(block_, shared);
    putVarint(block_, key.size() - shared);
    putVarint(block_, value.size());
    block_.append(key, shared, std::string::npos);
    block_ += value;
    last_key_ = key;
    ++entries_in_block_;
    if (block_.size() >= block_size_) flushBlock();
  }

  std::string finish() {
    if (entries_in_block_ > 0) flushBlock();
    const auto metaindex = writeBlock(finishBlock(""));  // empty metaindex
    std::string index_block;
    for (std::size_t i = 0; i < index_.size(); ++i) {
      if (i % std::size_t(restart_interval_) == 0) index_restarts_.push_back(std::uint32_t(index_block.size()));
      std::string handle;
      putVarint(handle, index_[i].second.first);
      putVarint(handle, index_[i].second.second);
      putVarint(index_block, 0);  // index keys stored whole: they are short
      putVarint(index_block, index_[i].first.size());
      putVarint(index_block, handle.size());
      index_block += index_[i].first + handle;
    }
    restarts_ = index_restarts_;
    const auto index = writeBlock(finishBlock(index_block));
    std::string footer;
    putVarint(footer, metaindex.first);
    putVarint(footer, metaindex.second);
    putVarint(footer, index.first);
    putVarint(footer, index.second);
    footer.resize(40, '\0');
    putFixed64(footer, 0xdb4775248b80fb57ull);
    return file_ + footer;
  }

  int dataBlocks() const { return int(index_.size()); }

 private:
  std::string finishBlock(std::string block) {
    if (restarts_.empty()) restarts_.push_back(0);
    for (auto r : restarts_) putFixed32(block, r);
    putFixed32(block, std::uint32_t(restarts_.size()));
    restarts_.clear();
    return block;
  }

  std::pair<std::uint64_t, std::uint64_t> writeBlock(const std::string& contents) {
    const bool compress = snappy_ && !contents.empty();
    const std::string stored = compress ? snappyLiterals(contents) : contents;
    const std::pair<std::uint64_t, std::uint64_t> handle{file_.size(), stored.size()};
    file_ += stored;
    const char type = compress ? 1 : 0;
    file_.push_back(type);
    putFixed32(file_, maskCrc(crc32cExtend(crc32c(stored), std::string(1, type))));
    return handle;
  }

  void flushBlock() {
    const auto handle = writeBlock(finishBlock(block_));
    index_.push_back({last_key_, handle});  // the last key is a valid separator
    block_.clear();
    entries_in_block_ = 0;
  }

  std::size_t block_size_;
  int restart_interval_;
  bool snappy_;
  std::string file_, block_, last_key_;
  int entries_in_block_ = 0;
  std::vector<std::uint32_t> restarts_, index_restarts_;
  std::vector<std::pair<std::string, std::pair<std::uint64_t, std::uint64_t>>> index_;
};

struct BundleTensor {
  BundleTensor(std::string n, DataType t, std::vector<std::int64_t> s, std::string d,
               std::optional<std::uint32_t> c = std::nullopt)
      : name(std::move(n)), dtype(t), shape(std::move(s)), data(std::move(d)), crc(c) {}
  std::string name;
  DataType dtype = DataType::Float;
  std::vector<std::int64_t> shape;
  std::string data;                  // little-endian values (strings: stringTensorBytes)
  std::optional<std::uint32_t> crc;  // strings: the entry's CRC (else the CRC of data)
};

// A string tensor's bytes as a bundle stores them (varint lengths, the masked CRC-32C of the
// lengths taken as little-endian uint32, the strings) and the CRC-32C its entry records.
inline std::string stringTensorBytes(const std::vector<std::string>& strings, std::uint32_t& crc) {
  std::string out;
  crc = 0;
  for (const auto& str : strings) {
    putVarint(out, str.size());
    std::string l32;
    putFixed32(l32, std::uint32_t(str.size()));
    crc = crc32cExtend(crc, l32);
  }
  std::string checksum;
  putFixed32(checksum, maskCrc(crc));
  out += checksum;
  crc = crc32cExtend(crc, checksum);
  for (const auto& str : strings) {
    out += str;
    crc = crc32cExtend(crc, str);
  }
  return out;
}

// Writes PREFIX.index and PREFIX.data-*-of-N: tensor i goes to shard i % shards; `tensors`
// must be sorted by name (a table's keys are).
inline void writeBundle(const std::string& prefix, const std::vector<BundleTensor>& tensors,
                        int shards, bool snappy_index = false) {
  std::vector<std::string> shard_data(static_cast<std::size_t>(shards));
  TableWriter table(4096, 16, snappy_index);
  std::string header;
  fieldVarint(header, 1, std::uint64_t(shards));
  fieldVarint(header, 2, 0);  // little endian
  std::string version;
  fieldVarint(version, 1, 1);
  fieldBytes(header, 3, version);
  table.add("", header);
  for (std::size_t i = 0; i < tensors.size(); ++i) {
    const auto& t = tensors[i];
    const int shard = int(i % std::size_t(shards));
    std::string entry;
    fieldVarint(entry, 1, std::uint64_t(t.dtype));
    fieldBytes(entry, 2, tensorShapeProto(t.shape));
    if (shard) fieldVarint(entry, 3, std::uint64_t(shard));
    if (!shard_data[std::size_t(shard)].empty()) fieldVarint(entry, 4, shard_data[std::size_t(shard)].size());
    fieldVarint(entry, 5, t.data.size());
    fieldFixed32(entry, 6, maskCrc(t.crc ? *t.crc : crc32c(t.data)));
    shard_data[std::size_t(shard)] += t.data;
    table.add(t.name, entry);
  }
  std::ofstream(prefix + ".index", std::ios::binary) << table.finish();
  for (int s = 0; s < shards; ++s) {
    char suffix[40];
    std::snprintf(suffix, sizeof suffix, ".data-%05d-of-%05d", s, shards);
    std::ofstream(prefix + suffix, std::ios::binary) << shard_data[std::size_t(s)];
  }
}

// A GraphDef node; Const nodes carry their tensor in attr "value" as tensor_content.
inline std::string nodeDef(const std::string& name, const std::string& op,
                           const std::string& tensor_proto = "") {
  std::string node;
  fieldBytes(node, 1, name);
  fieldBytes(node, 2, op);
  if (!tensor_proto.empty()) {
    std::string attr_value, entry;
    fieldBytes(attr_value, 8, tensor_proto);
    fieldBytes(entry, 1, "value");
    fieldBytes(entry, 2, attr_value);
    fieldBytes(node, 5, entry);
  }
  return node;
}

inline std::string tensorProtoWithContent(DataType dtype, const std::vector<std::int64_t>& shape,
                                          const std::string& content) {
  std::string t;
  fieldVarint(t, 1, std::uint64_t(dtype));
  fieldBytes(t, 2, tensorShapeProto(shape));
  fieldBytes(t, 4, content);
  return t;
}

}  // namespace cnnsvo::tf::testing
