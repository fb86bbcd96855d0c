// Reading TensorFlow's files without TensorFlow (issue 8): the primitives against known answers
// (CRC-32C test vectors, hand-built Snappy and protobuf bytes), the real SavedModels of
// ../shared/data/tf against readings made by hand from their bytes and by `protoc --decode_raw`,
// synthetic monodepth-shaped checkpoints and frozen graphs converted bit for bit, and each kind
// of corrupt input rejected with a one-line error.
#include <gtest/gtest.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <bit>
#include <cmath>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <map>
#include <random>
#include <set>

#include "cnnsvo/depth/monodepth_graph.hpp"
#include "cnnsvo/depth/network_weights.hpp"
#include "cnnsvo/error.hpp"
#include "cnnsvo/tf/crc32c.hpp"
#include "cnnsvo/tf/graph_def.hpp"
#include "cnnsvo/tf/leveldb_table.hpp"
#include "cnnsvo/tf/model_files.hpp"
#include "cnnsvo/tf/monodepth_conversion.hpp"
#include "cnnsvo/tf/protobuf_wire.hpp"
#include "cnnsvo/tf/snappy.hpp"
#include "cnnsvo/tf/tensor_bundle.hpp"
#include "input_error.hpp"
#include "tf_test_writer.hpp"

using namespace cnnsvo;
using namespace cnnsvo::tf;
using namespace cnnsvo::tf::testing;
namespace fs = std::filesystem;

namespace {
const fs::path kTf = fs::path(CNNSVO_DATA_DIR) / "tf";

std::string readFile(const fs::path& p) {
  std::ifstream in(p, std::ios::binary);
  return {std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>()};
}

void writeFile(const fs::path& p, const std::string& bytes) {
  std::ofstream(p, std::ios::binary) << bytes;
}

// A folder of its own per test, removed afterwards.
class TempDir {
 public:
  explicit TempDir(const std::string& name)
      : path_(fs::temp_directory_path() / ("cnnsvo_tf_" + name + "_" + std::to_string(getpid()))) {
    fs::remove_all(path_);
    fs::create_directories(path_);
  }
  ~TempDir() { fs::remove_all(path_); }
  fs::path operator/(const std::string& s) const { return path_ / s; }
  const fs::path& path() const { return path_; }

 private:
  fs::path path_;
};

std::string floatBytes(const std::vector<float>& v) {
  return std::string(reinterpret_cast<const char*>(v.data()), v.size() * 4);
}

float floatAt(const std::string& bytes, std::size_t offset) {
  float f;
  std::memcpy(&f, bytes.data() + offset, 4);
  return f;
}

using cnnsvo::test::inputErrorOf;

#define EXPECT_HAS(text, part) EXPECT_NE(std::string(text).find(part), std::string::npos) << text
}  // namespace

// --- primitives -----------------------------------------------------------------------------

TEST(Crc32c, KnownAnswers) {
  // RFC 3720 B.4 and the common check value.
  EXPECT_EQ(crc32c("123456789"), 0xE3069283u);
  EXPECT_EQ(crc32c(std::string(32, '\0')), 0x8A9136AAu);
  EXPECT_EQ(crc32c(std::string(32, '\xff')), 0x62A8AB43u);
  std::string ascending;
  for (int i = 0; i < 32; ++i) ascending.push_back(char(i));
  EXPECT_EQ(crc32c(ascending), 0x46DD794Eu);
  // Extending equals one pass; masking is invertible and not the identity.
  EXPECT_EQ(crc32cExtend(crc32c("1234"), "56789"), crc32c("123456789"));
  for (std::uint32_t c : {0u, 1u, 0xE3069283u, 0xffffffffu}) {
    EXPECT_EQ(unmaskCrc(maskCrc(c)), c);
    EXPECT_NE(maskCrc(c), c);
  }
}

TEST(Snappy, LiteralsAndOverlappingCopies) {
  // 9 bytes: literal "abc", then a 1-byte-offset copy of 6 at distance 3 (overlapping itself).
  const std::string stream = std::string("\x09\x08" "abc" "\x09\x03", 7);
  EXPECT_EQ(snappyDecompress(stream, "t"), "abcabcabc");
  // Two-byte-offset copy (tag type 2) of 5 bytes at distance 4: "wxyz" + "wxyzw".
  const std::string two = std::string("\x09\x0c" "wxyz" "\x12\x04\x00", 9);
  EXPECT_EQ(snappyDecompress(two, "t"), "wxyzwxyzw");
  // A literal of 100 bytes: length - 1 in one byte after tag 60 << 2.
  std::string long_literal(100, 'q');
  std::string s;
  putVarint(s, 100);
  s += char(60 << 2);
  s += char(99);
  s += long_literal;
  EXPECT_EQ(snappyDecompress(s, "t"), long_literal);
  EXPECT_EQ(snappyDecompress(snappyLiterals(std::string(70000, 'z')), "t"), std::string(70000, 'z'));
}

TEST(Snappy, CorruptStreamsAreErrors) {
  EXPECT_HAS(inputErrorOf([] { snappyDecompress(std::string("\x05\x08" "abc" "\x09\x04", 7), "blk"); }),
             "offset");  // distance 4 before a 3-byte output
  EXPECT_HAS(inputErrorOf([] { snappyDecompress(std::string("\x05\x10" "ab", 4), "blk"); }),
             "stream ends");  // literal of 5 with 2 bytes left
  EXPECT_HAS(inputErrorOf([] { snappyDecompress(std::string("\x04\x08" "abc", 5), "blk"); }),
             "decoded 3");  // declares 4
  EXPECT_HAS(inputErrorOf([] { snappyDecompress(std::string("\xff\xff\xff\x7f\x00", 5), "blk"); }),
             "64 x");  // absurd declared length
  // A copy from distance 0 (no byte to repeat): "a" then a 1-byte-offset copy of 4 at offset 0.
  EXPECT_HAS(inputErrorOf([] { snappyDecompress(std::string("\x05\x00" "a" "\x01\x00", 5), "blk"); }),
             "offset within the 1 bytes written, found 0");
}

TEST(ProtobufWire, ReadsTheDocumentedExamples) {
  // protobuf.dev encoding guide: field 1 = 150, field 2 = "testing", packed field 4 = 3, 270, 86942.
  const std::string msg = std::string("\x08\x96\x01" "\x12\x07testing" "\x22\x06\x03\x8e\x02\x9e\xa7\x05", 20);
  WireReader r(msg, "m");
  WireField f;
  ASSERT_TRUE(r.next(f));
  EXPECT_EQ(f.number, 1u);
  EXPECT_EQ(f.value, 150u);
  ASSERT_TRUE(r.next(f));
  EXPECT_EQ(f.number, 2u);
  EXPECT_EQ(f.bytes, "testing");
  ASSERT_TRUE(r.next(f));
  std::vector<std::uint64_t> packed;
  appendVarints(f, packed, "m");
  EXPECT_EQ(packed, (std::vector<std::uint64_t>{3, 270, 86942}));
  EXPECT_FALSE(r.next(f));
}

TEST(ProtobufWire, MalformedMessagesAreErrors) {
  WireField f;
  EXPECT_HAS(inputErrorOf([&] { WireReader("\x08\x96", "m.pb").next(f); }), "m.pb");
  EXPECT_HAS(inputErrorOf([&] { WireReader("\x12\x09short", "m.pb").next(f); }), "more bytes");
  EXPECT_HAS(inputErrorOf([&] { WireReader("\x0b", "m.pb").next(f); }), "wire type");  // group
  // Field number 2^32 + 1: beyond protobuf's 2^29 - 1, not truncated into field 1.
  std::string huge_field;
  putVarint(huge_field, ((std::uint64_t(1) << 32) + 1) << 3);
  putVarint(huge_field, 1);
  EXPECT_HAS(inputErrorOf([&] { WireReader(huge_field, "m.pb").next(f); }), "field number");
  // Field number 0 (key 0x00, a varint 0): no field has it.
  EXPECT_HAS(inputErrorOf([&] { WireReader(std::string("\x00\x00", 2), "m.pb").next(f); }), "field number");
  // A packed array of fixed32 values 5 bytes long: not a whole number of values.
  WireReader packed(std::string("\x0a\x05" "abcde", 7), "m.pb");
  ASSERT_TRUE(packed.next(f));
  std::vector<std::uint32_t> values;
  EXPECT_HAS(inputErrorOf([&] { appendFixed32(f, values, "m.pb"); }), "packed array of 4-byte values");
  EXPECT_TRUE(values.empty());
}

TEST(TensorShapes, AShapeBeyondTheElementLimitIsRefusedBeforeAnythingIsAllocated) {
  // [2^62] would wrap its byte count to 0; [2^20, 2^20] is 2^40 elements of a splat constant.
  EXPECT_HAS(inputErrorOf([&] { parseTensorShape(tensorShapeProto({std::int64_t(1) << 62}), "g.pb"); }), "2^28");
  EXPECT_HAS(inputErrorOf([&] { parseTensorShape(tensorShapeProto({1 << 20, 1 << 20}), "g.pb"); }), "2^28");
  EXPECT_EQ(parseTensorShape(tensorShapeProto({3, 3, 512, 512}), "g.pb"), (std::vector<std::int64_t>{3, 3, 512, 512}));
  EXPECT_EQ(parseTensorShape(tensorShapeProto({0, std::int64_t(1) << 40}), "g.pb").size(), 2u) << "no elements";
  EXPECT_EQ(parseTensorShape(tensorShapeProto({std::int64_t(1) << 40, 0}), "g.pb").size(), 2u) << "in any order";
}

TEST(LeveldbTable, PrefixCompressionRestartsAndBlocks) {
  // 500 keys sharing long prefixes, blocks of 4 KiB, a restart every 16 entries; each value
  // names its key so a wrong prefix reconstruction shows.
  TableWriter writer(4096, 16, false);
  std::vector<std::pair<std::string, std::string>> expected;
  for (int i = 0; i < 500; ++i) {
    char key[64];
    std::snprintf(key, sizeof key, "model/encoder/Conv_%03d/weights/Adam_%d", i / 3, i % 3);
    expected.emplace_back(key, std::string("value of ") + key);
  }
  std::sort(expected.begin(), expected.end());
  for (const auto& [k, v] : expected) writer.add(k, v);
  const std::string file = writer.finish();
  EXPECT_GT(writer.dataBlocks(), 3);
  const TableEntries read = readLeveldbTable(file, "t.index");
  ASSERT_EQ(read.size(), expected.size());
  for (std::size_t i = 0; i < read.size(); ++i) EXPECT_EQ(read[i], expected[i]) << i;
  // The keys really were prefix-compressed: the file is smaller than the keys alone.
  std::size_t key_bytes = 0;
  for (const auto& [k, v] : expected) key_bytes += k.size() + v.size();
  EXPECT_LT(file.size(), key_bytes);
}

TEST(LeveldbTable, CorruptTablesAreErrors) {
  const std::string good = readFile(kTf / "saved_model_half_plus_three/variables/variables.index");
  ASSERT_EQ(readLeveldbTable(good, "v.index").size(), 4u);
  std::string bad_magic = good;
  bad_magic.back() ^= 1;
  EXPECT_HAS(inputErrorOf([&] { readLeveldbTable(bad_magic, "v.index"); }), "magic");
  std::string bad_block = good;
  bad_block[10] ^= 0x40;  // inside the data block
  EXPECT_HAS(inputErrorOf([&] { readLeveldbTable(bad_block, "v.index"); }), "CRC-32C");
  EXPECT_HAS(inputErrorOf([&] { readLeveldbTable(good.substr(0, 30), "v.index"); }), "48 bytes");
  // An index handle of size 2^64 - 5: size + trailer wraps to 0.
  std::string footer;
  putVarint(footer, 0);
  putVarint(footer, 0);  // metaindex
  putVarint(footer, 0);
  putVarint(footer, ~std::uint64_t(0) - 4);  // index
  footer.resize(40, '\0');
  putFixed64(footer, kTableMagic);
  EXPECT_HAS(inputErrorOf([&] { readLeveldbTable(std::string(16, 'x') + footer, "w.index"); }), "within the file");
  // A block entry whose key and value lengths wrap (1 + 2^64 - 1 = 0).
  std::string block;
  putVarint(block, 0);
  putVarint(block, 1);
  putVarint(block, ~std::uint64_t(0));
  block += "k";
  putFixed32(block, 0);  // restart offset 0
  putFixed32(block, 1);  // one restart
  EXPECT_HAS(inputErrorOf([&] { parseTableBlock(block, "b.index"); }), "within the block");
  // Two entries, "a" then "ab" sharing 1 byte; restart points at 0 and at the second entry (4):
  // a restart entry must store its key whole.
  const auto twoEntries = [](std::uint32_t second_restart) {
    std::string b;
    putVarint(b, 0);
    putVarint(b, 1);
    putVarint(b, 0);
    b += "a";
    putVarint(b, 1);
    putVarint(b, 1);
    putVarint(b, 0);
    b += "b";
    putFixed32(b, 0);
    putFixed32(b, second_restart);
    putFixed32(b, 2);
    return b;
  };
  EXPECT_HAS(inputErrorOf([&] { parseTableBlock(twoEntries(4), "b.index"); }), "a whole key at a restart point");
  // A restart offset in the middle of the first entry matches no entry's start.
  EXPECT_HAS(inputErrorOf([&] { parseTableBlock(twoEntries(2), "b.index"); }),
             "every restart offset at the start of an entry");
  // An index handle whose block ends 4 bytes before the end of the file: no room for its 5-byte
  // trailer (type and CRC).
  std::string short_trailer;
  putVarint(short_trailer, 0);
  putVarint(short_trailer, 0);
  putVarint(short_trailer, 60);  // 16 bytes + the 48-byte footer: 60 + 0 + 5 > 64
  putVarint(short_trailer, 0);
  short_trailer.resize(40, '\0');
  putFixed64(short_trailer, kTableMagic);
  EXPECT_HAS(inputErrorOf([&] { readLeveldbTable(std::string(16, 'x') + short_trailer, "w.index"); }), "truncated");
  // A data block whose key lies above its index separator ("b" filed under "a").
  std::string table;
  const auto writeBlock = [&](std::string contents) {
    putFixed32(contents, 0);  // one restart, at 0
    putFixed32(contents, 1);
    const std::pair<std::uint64_t, std::uint64_t> handle{table.size(), contents.size()};
    contents.push_back('\0');  // uncompressed
    table += contents;
    putFixed32(table, maskCrc(crc32c(contents)));
    return handle;
  };
  const auto entry = [](const std::string& key, const std::string& value) {
    std::string e;
    putVarint(e, 0);
    putVarint(e, key.size());
    putVarint(e, value.size());
    return e + key + value;
  };
  const auto data = writeBlock(entry("b", "value"));
  std::string handle;
  putVarint(handle, data.first);
  putVarint(handle, data.second);
  const auto index = writeBlock(entry("a", handle));
  std::string separator_footer;
  putVarint(separator_footer, 0);
  putVarint(separator_footer, 0);
  putVarint(separator_footer, index.first);
  putVarint(separator_footer, index.second);
  separator_footer.resize(40, '\0');
  putFixed64(separator_footer, kTableMagic);
  EXPECT_HAS(inputErrorOf([&] { readLeveldbTable(table + separator_footer, "s.index"); }),
             "not above its index separator a");
}

// --- the real TensorFlow files ---------------------------------------------------------------

// Read by hand from the bytes: each .data file holds the variables' float32 values at 4-byte
// steps in key order (xxd: 0000003f = 0.5, 00004040 = 3, 00000040 = 2); the index entries were
// decoded by hand (half_plus_three's "a": dtype 1, empty shape, size 4, crc32c bytes 06 38 27 1f).
struct RealVariable {
  std::string name;
  float value;
};

const std::map<std::string, std::vector<RealVariable>> kRealVariables = {
    {"saved_model_counter", {{"counter", 0.0f}}},
    {"saved_model_half_plus_three", {{"a", 0.5f}, {"b", 3.0f}, {"c", 3.0f}}},
    {"saved_model_half_plus_two_cpu", {{"a", 0.5f}, {"a2", 0.5f}, {"b", 2.0f}, {"c", 3.0f}, {"c2", 3.0f}}},
};

TEST(RealTensorFlowFiles, EveryVariableOfEachBundle) {
  for (const auto& [model, variables] : kRealVariables) {
    SCOPED_TRACE(model);
    const fs::path prefix = kTf / model / "variables" / "variables";
    const std::string data = readFile(prefix.string() + ".data-00000-of-00001");
    const TensorBundle bundle(prefix.string());
    ASSERT_EQ(bundle.entries().size(), variables.size());
    for (std::size_t i = 0; i < variables.size(); ++i) {
      const BundleEntry& e = bundle.entries()[i];
      EXPECT_EQ(e.name, variables[i].name);
      EXPECT_EQ(e.dtype, DataType::Float);
      EXPECT_TRUE(e.shape.empty());  // scalars
      EXPECT_EQ(e.offset, 4 * i);
      EXPECT_EQ(e.size, 4u);
      EXPECT_EQ(floatAt(data, 4 * i), variables[i].value);  // the bytes themselves
      const Tensor t = bundle.read(e);
      EXPECT_EQ(t.floats("t"), std::vector<float>{variables[i].value});
      EXPECT_EQ(maskCrc(crc32c(data.substr(4 * i, 4))), e.masked_crc32c);
    }
  }
  // half_plus_two_cpu's index is Snappy-compressed (its block trailer's type byte is 1).
  const std::string index = readFile(kTf / "saved_model_half_plus_two_cpu/variables/variables.index");
  EXPECT_EQ(index[0], 'd');  // varint 100: the uncompressed block length
  // The entry of "a" decoded by hand from half_plus_three's index bytes.
  const TensorBundle three((kTf / "saved_model_half_plus_three/variables/variables").string());
  EXPECT_EQ(three.entries()[0].masked_crc32c, 0x1f273806u);
}

// The Const nodes of each graph as `protoc --decode_raw saved_model.pb` lists them (the
// nodes under SavedModel.meta_graphs.graph_def.node whose op is "Const").
const std::map<std::string, std::vector<std::string>> kRealConstNodes = {
    {"saved_model_counter",
     {"counter/initial_value", "incr_counter_op/AssignAdd/value", "reset_counter_op/Assign/value",
      "save/Const", "save/StringJoin/inputs_1", "save/num_shards", "save/ShardedFilename/shard",
      "save/SaveV2/tensor_names", "save/SaveV2/shape_and_slices", "save/RestoreV2/tensor_names",
      "save/RestoreV2/shape_and_slices"}},
    {"saved_model_half_plus_three",
     {"a/initial_value", "b/initial_value", "c/initial_value", "ParseExample/Const",
      "ParseExample/ParseExample/names", "ParseExample/ParseExample/dense_keys_0", "Const",
      "filename_tensor/initial_value", "Assign/value", "save/Const", "save/StringJoin/inputs_1",
      "save/num_shards", "save/ShardedFilename/shard", "save/SaveV2/tensor_names",
      "save/SaveV2/shape_and_slices", "save/RestoreV2/tensor_names", "save/RestoreV2/shape_and_slices",
      "save/RestoreV2_1/tensor_names", "save/RestoreV2_1/shape_and_slices",
      "save/RestoreV2_2/tensor_names", "save/RestoreV2_2/shape_and_slices"}},
    {"saved_model_half_plus_two_cpu",
     {"a/initial_value", "b/initial_value", "c/initial_value", "ParseExample/Const",
      "ParseExample/key_x2", "ParseExample/Reshape/shape", "ParseExample/ParseExample/names",
      "ParseExample/ParseExample/dense_keys_0", "ParseExample/ParseExample/dense_keys_1",
      "a2/initial_value", "c2/initial_value", "Const", "filename_tensor/initial_value",
      "Assign/value", "save/filename/input", "save/StringJoin/inputs_1", "save/num_shards",
      "save/ShardedFilename/shard", "save/SaveV2/tensor_names", "save/SaveV2/shape_and_slices",
      "save/RestoreV2/tensor_names", "save/RestoreV2/shape_and_slices"}},
};

TEST(RealTensorFlowFiles, ConstNodesOfTheSavedModelGraphs) {
  for (const auto& [model, names] : kRealConstNodes) {
    SCOPED_TRACE(model);
    const fs::path pb = kTf / model / "saved_model.pb";
    const std::string bytes = readFile(pb);
    const auto graphs = savedModelGraphs(bytes, pb.string());
    ASSERT_EQ(graphs.size(), 1u);
    const GraphContents g = parseGraphDef(graphs[0], pb.string());
    std::vector<std::string> found;
    for (const auto& c : g.constants) found.push_back(c.name);
    EXPECT_EQ(found, names);
    EXPECT_GT(g.nodes.size(), names.size());
    // The initial values equal the variables saved in the bundle.
    for (const auto& c : g.constants) {
      for (const auto& v : kRealVariables.at(model))
        if (c.name == v.name + "/initial_value") {
          EXPECT_EQ(c.floats("t"), std::vector<float>{v.value});
        }
      // The Saver's list of what it saved (string_val) names exactly the bundle's variables.
      if (c.name == "save/SaveV2/tensor_names") {
        std::vector<std::string> saved;
        for (const auto& v : kRealVariables.at(model)) saved.push_back(v.name);
        EXPECT_EQ(c.strings, saved);
      }
      if (c.name == "save/num_shards") {  // int32 scalar 1 in int_val
        ASSERT_EQ(c.dtype, DataType::Int32);
        std::int32_t shards;
        std::memcpy(&shards, c.data.data(), 4);
        EXPECT_EQ(shards, 1);
      }
    }
  }
}

TEST(RealTensorFlowFiles, SavedModelFolderListsVariablesThenConstants) {
  const ModelFiles files = identifyModelFiles((kTf / "saved_model_half_plus_three").string());
  EXPECT_EQ(files.format, ModelFormat::SavedModel);
  std::vector<std::string> variables, constants;
  forEachTensor(files, [](const std::string&) { return true; }, [&](Tensor&& t, TensorOrigin o) {
    (o == TensorOrigin::Variable ? variables : constants).push_back(t.name);
  });
  EXPECT_EQ(variables, (std::vector<std::string>{"a", "b", "c"}));
  EXPECT_EQ(constants, kRealConstNodes.at("saved_model_half_plus_three"));
  // The same bundle by its prefix and by its .index file.
  const std::string prefix = (kTf / "saved_model_half_plus_three/variables/variables").string();
  EXPECT_EQ(identifyModelFiles(prefix).bundle_prefix, prefix);
  EXPECT_EQ(identifyModelFiles(prefix + ".index").bundle_prefix, prefix);
  EXPECT_HAS(inputErrorOf([] { identifyModelFiles("/nonexistent/model"); }), "/nonexistent/model");
  // saved_model.pb named from inside its folder: the folder is ".".
  const fs::path before = fs::current_path();
  fs::current_path(kTf / "saved_model_half_plus_three");
  const ModelFiles bare = identifyModelFiles("saved_model.pb");
  fs::current_path(before);
  EXPECT_EQ(bare.format, ModelFormat::SavedModel);
  EXPECT_EQ(bare.bundle_prefix, "./variables/variables");
  // Without its variables/ (a copy that lost it): the program lists the constants and says so.
  TempDir dir("no_variables");
  const fs::path copy = dir / "model";
  fs::create_directories(copy);
  fs::copy_file(kTf / "saved_model_half_plus_three" / "saved_model.pb", copy / "saved_model.pb");
  EXPECT_TRUE(identifyModelFiles(copy.string()).bundle_prefix.empty());
  const fs::path log = dir / "list.log";
  ASSERT_EQ(std::system((std::string(CNNSVO_BIN_DIR) + "/cnnsvo-convert " + copy.string() + " --list > " +
                         log.string() + " 2>&1").c_str()), 0) << readFile(log);
  EXPECT_HAS(readFile(log), "cnnsvo-convert: warning: " + copy.string() +
                                " has no variables/variables.index: only the graph's constants are read");
}

TEST(TensorBundle, ABigEndianHeaderOrAShardBeyondTheCountIsRefusedWhenOpened) {
  TempDir dir("header");
  const auto indexWith = [&](const std::string& name, std::uint64_t endianness, std::uint64_t shard) {
    TableWriter table(4096, 16, false);
    std::string header;
    fieldVarint(header, 1, 1);  // one shard
    fieldVarint(header, 2, endianness);
    table.add("", header);
    std::string entry;
    fieldVarint(entry, 1, std::uint64_t(DataType::Float));
    fieldBytes(entry, 2, tensorShapeProto({1}));
    fieldVarint(entry, 3, shard);
    fieldVarint(entry, 5, 4);
    table.add("w", entry);
    writeFile(dir / (name + ".index"), table.finish());
    return (dir / name).string();
  };
  EXPECT_NO_THROW(TensorBundle(indexWith("good", 0, 0)));
  EXPECT_HAS(inputErrorOf([&] { TensorBundle(indexWith("big", 1, 0)); }), "little-endian");
  EXPECT_HAS(inputErrorOf([&] { TensorBundle(indexWith("beyond", 0, 1)); }), "a shard id below num_shards 1");
}

TEST(TensorProto, HalfValuesAndNoMoreTypedValuesThanElements) {
  // IEEE half bits: 1.0 (0x3c00), -2.0 (0xc000), the smallest subnormal 2^-24 (0x0001), +inf.
  Tensor half;
  half.name = "h";
  half.dtype = DataType::Half;
  half.shape = {4};
  for (const std::uint16_t bits : {0x3c00, 0xc000, 0x0001, 0x7c00}) {
    half.data.push_back(char(bits & 0xff));
    half.data.push_back(char(bits >> 8));
  }
  half.has_values = true;
  const std::vector<float> v = half.floats("h.pb");
  ASSERT_EQ(v.size(), 4u);
  EXPECT_EQ(v[0], 1.0f);
  EXPECT_EQ(v[1], -2.0f);
  EXPECT_EQ(v[2], std::ldexp(1.0f, -24));
  EXPECT_TRUE(std::isinf(v[3]) && v[3] > 0);
  // A float tensor of shape [2] with three float_val entries (field 5): one too many.
  std::string proto;
  fieldVarint(proto, 1, std::uint64_t(DataType::Float));
  fieldBytes(proto, 2, tensorShapeProto({2}));
  for (const float f : {1.0f, 2.0f, 3.0f}) fieldFixed32(proto, 5, std::bit_cast<std::uint32_t>(f));
  EXPECT_HAS(inputErrorOf([&] { parseTensorProto(proto, "c", "g.pb"); }), "at most 2 values, found 3");
  // Two of them: the tensor as given; one: splat.
  std::string two;
  fieldVarint(two, 1, std::uint64_t(DataType::Float));
  fieldBytes(two, 2, tensorShapeProto({3}));
  fieldFixed32(two, 5, std::bit_cast<std::uint32_t>(4.0f));
  EXPECT_EQ(parseTensorProto(two, "c", "g.pb").floats("g.pb"), (std::vector<float>{4.0f, 4.0f, 4.0f}));
}

TEST(TensorBundle, StringTensorsAndTheirTwoChecksums) {
  TempDir dir("strings");
  const std::vector<std::string> values{"model", "", std::string(300, 'x'), "encoder/Conv"};
  std::uint32_t crc = 0;
  const std::string bytes = stringTensorBytes(values, crc);
  const std::string prefix = (dir / "strings").string();
  std::vector<BundleTensor> tensors{{"a_float", DataType::Float, {1}, floatBytes({2.5f})},
                                    {"names", DataType::String, {2, 2}, bytes, crc}};
  writeBundle(prefix, tensors, 1);
  const TensorBundle bundle(prefix);
  const Tensor t = bundle.read(bundle.entries()[1]);
  EXPECT_TRUE(t.has_values);
  EXPECT_EQ(t.strings, values);
  // A damaged length checksum, then a damaged string byte: each its own error.
  const std::string shard = prefix + ".data-00000-of-00001";
  const std::string good = readFile(shard);
  const std::size_t string_start = 4;  // after the float
  std::string bad = good;
  bad[string_start + 1 + 1 + 2 + 1 + 1] ^= 0x01;  // the length checksum (4 varints: 1,1,2,1 bytes)
  writeFile(shard, bad);
  EXPECT_HAS(inputErrorOf([&] { bundle.read(bundle.entries()[1]); }), "string lengths");
  bad = good;
  bad.back() ^= 0x01;  // the last string's last byte
  writeFile(shard, bad);
  EXPECT_HAS(inputErrorOf([&] { bundle.read(bundle.entries()[1]); }), "CRC-32C");
  // A string tensor whose shape claims more strings than its bytes can hold lengths for (each
  // takes a byte at least): refused before a vector of 2^27 lengths is made.
  const std::string many = (dir / "many").string();
  writeBundle(many, {{"names", DataType::String, {std::int64_t(1) << 27}, bytes, crc}}, 1);
  const TensorBundle many_bundle(many);
  EXPECT_HAS(inputErrorOf([&] { many_bundle.read(many_bundle.entries()[0]); }), "string lengths within");
}

// --- synthetic monodepth-shaped files --------------------------------------------------------

namespace {
// The 162 tensors of the network with deterministic values (every bit pattern distinct enough
// that a swapped or shifted tensor shows), plus what a training checkpoint also holds: Adam
// slots for each, the beta powers and the global step.
struct MonodepthTensors {
  std::vector<BundleTensor> conv;    // sorted by name
  std::vector<BundleTensor> extras;  // slots and counters
};

const MonodepthTensors& monodepthTensors() {
  static const MonodepthTensors tensors = [] {
    MonodepthTensors m;
    const depth::NetworkGraph g = depth::buildMonodepthResnet50(512, 256);
    std::mt19937 rng(8);
    std::uniform_real_distribution<float> u(-0.5f, 0.5f);
    for (const depth::Op* op : g.convolutions()) {
      const auto w = op->weightShape(g.tensors);
      for (const auto& [suffix, shape] : {std::pair{std::string("/weights"), w},
                                          std::pair{std::string("/biases"), std::vector<std::int64_t>{w[3]}}}) {
        std::int64_t n = 1;
        for (auto d : shape) n *= d;
        std::vector<float> v(static_cast<std::size_t>(n));
        for (auto& x : v) x = u(rng);
        m.conv.push_back({op->name + suffix, DataType::Float, shape, floatBytes(v)});
        // Slots have the variable's shape in TensorFlow; small ones keep the test light, and
        // they must be skipped whatever they hold.
        m.extras.push_back({op->name + suffix + "/Adam", DataType::Float, {2}, floatBytes({1.f, 2.f})});
        m.extras.push_back({op->name + suffix + "/Adam_1", DataType::Float, {2}, floatBytes({3.f, 4.f})});
      }
    }
    m.extras.push_back({"beta1_power", DataType::Float, {}, floatBytes({0.9f})});
    m.extras.push_back({"beta2_power", DataType::Float, {}, floatBytes({0.999f})});
    std::string step(8, '\0');
    step[0] = char(0x10);
    m.extras.push_back({"global_step", DataType::Int64, {}, step});
    std::sort(m.conv.begin(), m.conv.end(), [](auto& a, auto& b) { return a.name < b.name; });
    return m;
  }();
  return tensors;
}

std::vector<BundleTensor> sortedByName(std::vector<BundleTensor> v) {
  std::sort(v.begin(), v.end(), [](auto& a, auto& b) { return a.name < b.name; });
  return v;
}

void expectBitForBit(const depth::NetworkWeights& weights) {
  const auto& conv = monodepthTensors().conv;
  ASSERT_EQ(weights.size(), 162u);
  ASSERT_EQ(conv.size(), 162u);
  for (const auto& t : conv) {
    const auto it = weights.find(t.name);
    ASSERT_NE(it, weights.end()) << t.name;
    EXPECT_EQ(it->second.shape, t.shape) << t.name;
    ASSERT_EQ(it->second.values.size() * 4, t.data.size()) << t.name;
    EXPECT_EQ(std::memcmp(it->second.values.data(), t.data.data(), t.data.size()), 0) << t.name;
  }
}
}  // namespace

TEST(MonodepthConversion, CheckpointWithOptimizerSlotsOverThreeShards) {
  TempDir dir("checkpoint");
  std::vector<BundleTensor> all = monodepthTensors().conv;
  for (const auto& e : monodepthTensors().extras) all.push_back(e);
  all = sortedByName(std::move(all));
  const std::string prefix = (dir / "model_city2kitti_resnet").string();
  writeBundle(prefix, all, 3, /*snappy_index=*/true);

  const TensorBundle bundle(prefix);
  EXPECT_EQ(bundle.shardCount(), 3);
  EXPECT_EQ(bundle.entries().size(), all.size());

  // The program users run, on the .index file: the safetensors file it writes is what the
  // network loads, and it holds the 162 tensors bit for bit.
  const std::string out = (dir / "weights.safetensors").string();
  const std::string log = (dir / "convert.log").string();
  const std::string convert = std::string(CNNSVO_BIN_DIR) + "/cnnsvo-convert " + prefix + ".index";
  ASSERT_EQ(std::system((convert + " -o " + out + " > " + log + " 2>&1").c_str()), 0) << readFile(log);
  EXPECT_HAS(readFile(log), "162 tensors");
  expectBitForBit(depth::readSafetensors(out));
  // --list names every tensor, slots included, and writes nothing.
  ASSERT_EQ(std::system((convert + " --list > " + log + " 2>&1").c_str()), 0) << readFile(log);
  const std::string listing = readFile(log);
  EXPECT_HAS(listing, "model/decoder/Conv_15/biases  float  [2]  variable");
  EXPECT_HAS(listing, "model/encoder/Conv/weights/Adam_1  float  [2]  variable = 3 4");
  EXPECT_HAS(listing, "global_step  int64  []  variable = 16");
  EXPECT_HAS(listing, std::to_string(all.size()) + " tensors; 162 named like");
  // --list with an output: which was meant is unsaid (the output was ignored).
  const std::string other = (dir / "other.safetensors").string();
  EXPECT_NE(std::system((convert + " --list -o " + other + " > " + log + " 2>&1").c_str()), 0);
  EXPECT_HAS(readFile(log), "-o: " + other + " with --list: expected no output");
  EXPECT_FALSE(std::filesystem::exists(other));
  // An output onto one of the checkpoint's data shards (an input as much as the .index), a
  // folder, or a path in a folder that does not exist: refused before the model is read, the
  // files left as they were.
  const std::string shard = prefix + ".data-00001-of-00003";
  const std::string shard_bytes = readFile(shard);
  EXPECT_EQ(std::system((convert + " -o " + shard + " > " + log + " 2>&1").c_str()) >> 8, 2);
  EXPECT_HAS(readFile(log), "--output: " + shard + ": expected a file other than INPUT (a data shard)'s");
  EXPECT_EQ(readFile(shard), shard_bytes);
  EXPECT_EQ(std::system((convert + " -o " + dir.path().string() + " > " + log + " 2>&1").c_str()) >> 8, 2);
  EXPECT_HAS(readFile(log), "--output: " + dir.path().string() + ": expected a file path (it is a folder)");
  const std::string nowhere = (dir / "missing" / "w.safetensors").string();
  EXPECT_EQ(std::system((convert + " -o " + nowhere + " > " + log + " 2>&1").c_str()) >> 8, 2);
  EXPECT_HAS(readFile(log), "--output: " + nowhere + ": expected a path in an existing folder");
  // A SavedModel named "." from inside its folder (its graph a real one, the weights its
  // variables): the default output takes the folder's name, not "..safetensors".
  const fs::path saved = dir / "monodepth_saved";
  fs::create_directories(saved / "variables");
  fs::copy_file(kTf / "saved_model_half_plus_three" / "saved_model.pb", saved / "saved_model.pb");
  writeBundle((saved / "variables" / "variables").string(), all, 1, false);
  const std::string in_folder = "cd " + saved.string() + " && " + std::string(CNNSVO_BIN_DIR) +
                                "/cnnsvo-convert . > " + log + " 2>&1";
  ASSERT_EQ(std::system(in_folder.c_str()), 0) << readFile(log);
  EXPECT_TRUE(fs::exists(saved / "monodepth_saved.safetensors"));
  expectBitForBit(depth::readSafetensors((saved / "monodepth_saved.safetensors").string()));
}

TEST(MonodepthConversion, FrozenGraphWithConstNodes) {
  TempDir dir("frozen");
  std::string graph;
  fieldBytes(graph, 1, nodeDef("input", "Placeholder"));
  for (const auto& t : monodepthTensors().conv) {
    fieldBytes(graph, 1, nodeDef(t.name, "Const", tensorProtoWithContent(t.dtype, t.shape, t.data)));
    fieldBytes(graph, 1, nodeDef(t.name + "/read", "Identity"));
  }
  // A splat constant (one float_val for four elements) that is not a network tensor.
  std::string splat;
  fieldVarint(splat, 1, 1);
  fieldBytes(splat, 2, tensorShapeProto({4}));
  fieldFixed32(splat, 5, 0x3fc00000u);  // 1.5
  fieldBytes(graph, 1, nodeDef("model/scale", "Const", splat));
  const fs::path pb = dir / "monodepth_frozen.pb";
  writeFile(pb, graph);

  const ModelFiles files = identifyModelFiles(pb.string());
  EXPECT_EQ(files.format, ModelFormat::FrozenGraph);
  expectBitForBit(monodepthWeights(files));
  const GraphContents contents = parseGraphDef(graph, "g");
  EXPECT_EQ(contents.nodes.size(), 1 + 2 * 162 + 1u);
  EXPECT_EQ(contents.constants.back().floats("g"), std::vector<float>(4, 1.5f));
}

// --- corrupt inputs: one clear error each ----------------------------------------------------

namespace {
// A bundle of the first convolution only (weights right, biases as given): small, and enough
// for every error that comes before the completeness check.
std::string firstConvBundle(const TempDir& dir, const std::string& name, BundleTensor biases) {
  const auto& conv = monodepthTensors().conv;
  const auto w = std::find_if(conv.begin(), conv.end(),
                              [](auto& t) { return t.name == "model/encoder/Conv/weights"; });
  const std::string prefix = (dir / name).string();
  writeBundle(prefix, sortedByName({*w, std::move(biases)}), 2);
  return prefix;
}

BundleTensor goodFirstBiases() {
  return {"model/encoder/Conv/biases", DataType::Float, {64}, floatBytes(std::vector<float>(64, 0.25f))};
}
}  // namespace

TEST(MonodepthConversion, CorruptInputsAreOneLineErrors) {
  TempDir dir("corrupt");
  auto convert = [](const std::string& input) {
    return inputErrorOf([&] { monodepthWeights(identifyModelFiles(input)); });
  };
  auto oneLine = [](const std::string& msg) { EXPECT_EQ(msg.find('\n'), std::string::npos) << msg; };

  // A complete first convolution reaches the completeness check: the next tensor is missing.
  const std::string good = firstConvBundle(dir, "good", goodFirstBiases());
  std::string msg = convert(good);
  EXPECT_HAS(msg, "model/encoder/Conv_1/weights");
  EXPECT_HAS(msg, "missing");
  oneLine(msg);

  // Wrong magic in the index.
  std::string index = readFile(good + ".index");
  index.back() ^= 0x01;
  writeFile(dir / "magic.index", index);
  fs::copy_file(good + ".data-00000-of-00002", dir / "magic.data-00000-of-00002");
  fs::copy_file(good + ".data-00001-of-00002", dir / "magic.data-00001-of-00002");
  msg = convert((dir / "magic").string());
  EXPECT_HAS(msg, "magic.index");
  EXPECT_HAS(msg, "magic");
  oneLine(msg);

  // Truncated shard: the biases (shard 0, sorted first) lose their last byte... and the
  // weights in shard 1 are cut.
  const std::string shard1 = good + ".data-00001-of-00002";
  const std::string kept = readFile(shard1);
  writeFile(shard1, kept.substr(0, kept.size() / 2));
  msg = convert(good);
  EXPECT_HAS(msg, "data-00001-of-00002");
  EXPECT_HAS(msg, "truncated");
  oneLine(msg);

  // CRC mismatch: one flipped bit in the weights.
  std::string flipped = kept;
  flipped[1000] ^= 0x10;
  writeFile(shard1, flipped);
  msg = convert(good);
  EXPECT_HAS(msg, "model/encoder/Conv/weights");
  EXPECT_HAS(msg, "CRC-32C");
  oneLine(msg);
  writeFile(shard1, kept);

  // Unsupported dtype: int32 biases.
  msg = convert(firstConvBundle(dir, "int32", {"model/encoder/Conv/biases", DataType::Int32, {64},
                                               std::string(256, '\0')}));
  EXPECT_HAS(msg, "model/encoder/Conv/biases");
  EXPECT_HAS(msg, "unsupported dtype");
  oneLine(msg);

  // Wrong shape: 65 biases for 64 output channels.
  msg = convert(firstConvBundle(dir, "shape", {"model/encoder/Conv/biases", DataType::Float, {65},
                                               floatBytes(std::vector<float>(65, 0.f))}));
  EXPECT_HAS(msg, "model/encoder/Conv/biases");
  EXPECT_HAS(msg, "[64]");
  EXPECT_HAS(msg, "[65]");
  oneLine(msg);

  // A size in the index that disagrees with dtype and shape.
  BundleTensor short_biases = goodFirstBiases();
  short_biases.shape = {32};
  msg = convert(firstConvBundle(dir, "size", short_biases));  // 256 bytes for 32 floats
  EXPECT_HAS(msg, "128 bytes");
  oneLine(msg);

  // A GraphDef whose Const claims more bytes than tensor_content holds.
  std::string graph;
  fieldBytes(graph, 1, nodeDef("model/encoder/Conv/biases", "Const",
                               tensorProtoWithContent(DataType::Float, {64}, std::string(100, '\0'))));
  writeFile(dir / "short.pb", graph);
  msg = convert((dir / "short.pb").string());
  EXPECT_HAS(msg, "tensor_content of 256 bytes");
  oneLine(msg);

  // An empty frozen graph (a download cut at its start) is no model of 0 tensors.
  writeFile(dir / "empty.pb", "");
  msg = convert((dir / "empty.pb").string());
  EXPECT_HAS(msg, "empty.pb");
  EXPECT_HAS(msg, "at least one node");
  oneLine(msg);
  msg = inputErrorOf([&] { forEachTensor(identifyModelFiles((dir / "empty.pb").string()),
                                         [](const std::string&) { return true; }, [](Tensor&&, TensorOrigin) {}); });
  EXPECT_HAS(msg, "the graph is empty");

  // Not a model at all.
  msg = convert((dir / "nothing").string());
  EXPECT_HAS(msg, "checkpoint prefix");

  // The program: exit status 2, one line on stderr, and an existing output file left as it was.
  const fs::path out = dir / "existing.safetensors";
  writeFile(out, "keep me");
  const fs::path err = dir / "stderr.txt";
  const std::string cmd = std::string(CNNSVO_BIN_DIR) + "/cnnsvo-convert " + good + " -o " +
                          out.string() + " 2> " + err.string();
  const int status = std::system(cmd.c_str());
  EXPECT_TRUE(WIFEXITED(status) && WEXITSTATUS(status) == 2) << status;
  const std::string printed = readFile(err);
  EXPECT_HAS(printed, "cnnsvo-convert: error: ");
  EXPECT_EQ(std::count(printed.begin(), printed.end(), '\n'), 1) << printed;
  EXPECT_EQ(readFile(out), "keep me");
}
