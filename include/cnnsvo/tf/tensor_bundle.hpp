#pragma once
// TensorFlow's checkpoint format V2, a "tensor bundle" (tensorflow/core/util/tensor_bundle):
// PREFIX.index is a LevelDB table whose key "" holds a BundleHeaderProto {num_shards = 1,
// endianness = 2, version = 3} and whose other keys are tensor names with a BundleEntryProto
// {dtype = 1, shape = 2, shard_id = 3, offset = 4, size = 5, crc32c = 6 (fixed32, masked),
// slices = 7}; the bytes of each tensor lie in PREFIX.data-SSSSS-of-NNNNN.
#include <cstdint>
#include <string>
#include <vector>

#include "cnnsvo/tf/tensor.hpp"

namespace cnnsvo::tf {

struct BundleEntry {
  std::string name;
  DataType dtype = DataType::Invalid;
  std::vector<std::int64_t> shape;
  int shard_id = 0;
  std::uint64_t offset = 0, size = 0;
  std::uint32_t masked_crc32c = 0;
  bool sliced = false;  // a partitioned variable: its data lives in slice entries
};

class TensorBundle {
 public:
  // Reads and checks PREFIX.index (InputError naming it: missing, not a table, a corrupt
  // block, a big-endian bundle, an entry naming a shard beyond num_shards).
  explicit TensorBundle(std::string prefix);

  const std::string& prefix() const { return prefix_; }
  int shardCount() const { return num_shards_; }
  const std::vector<BundleEntry>& entries() const { return entries_; }
  std::string shardPath(int shard_id) const;  // PREFIX.data-00000-of-00001

  // The tensor with its bytes read from its shard and checked: the size agrees with dtype and
  // shape, the bytes lie within the shard, and their CRC-32C matches the entry's (InputError
  // naming the shard and the tensor otherwise). Strings and partitioned variables come without
  // values (has_values false).
  Tensor read(const BundleEntry& entry) const;

 private:
  std::string prefix_;
  int num_shards_ = 1;
  std::vector<BundleEntry> entries_;
};

// Whether `path` names a bundle: PATH.index exists.
bool isTensorBundlePrefix(const std::string& path);

}  // namespace cnnsvo::tf
