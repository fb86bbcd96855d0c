// The network core that needs no GPU: the monodepth ResNet50 graph against the reference layer
// table (../shared/reference/cnnsvo_svo_monodepth.md 3.3), safetensors weights, and the
// disparity-to-depth formula.
#include <gtest/gtest.h>

#include <cmath>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <limits>

#include "cnnsvo/depth/disparity_to_depth.hpp"
#include "cnnsvo/depth/network_weights.hpp"
#include "cnnsvo/depth/twin_comparison.hpp"
#include "cnnsvo/error.hpp"
#include "temp_dir.hpp"

using namespace cnnsvo;
using namespace cnnsvo::depth;
namespace fs = std::filesystem;

namespace {
const Op& convNamed(const NetworkGraph& g, const std::string& name) {
  for (const Op* op : g.convolutions())
    if (op->name == name) return *op;
  throw std::runtime_error("no conv " + name);
}

std::vector<std::int64_t> weightShape(const NetworkGraph& g, const std::string& name) {
  return convNamed(g, name).weightShape(g.tensors);
}

class TempFile {
 public:
  explicit TempFile(const std::string& name)
      : path_(cnnsvo::test::uniqueTempPath("core_" + name).string()) {}
  ~TempFile() { fs::remove(path_); }
  const std::string& path() const { return path_; }

 private:
  std::string path_;
};

void writeAll(const std::string& path, const std::string& bytes) {
  std::ofstream(path, std::ios::binary) << bytes;
}

std::string safetensorsBytes(const std::string& header, const std::string& data) {
  std::string out(8, '\0');
  const std::uint64_t n = header.size();
  for (int i = 0; i < 8; ++i) out[size_t(i)] = char((n >> (8 * i)) & 0xff);
  return out + header + data;
}

void expectRejected(const std::string& bytes, const std::string& needle) {
  TempFile f("bad.safetensors");
  writeAll(f.path(), bytes);
  try {
    readSafetensors(f.path());
    FAIL() << "accepted; expected an error mentioning " << needle;
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find(f.path()), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find(needle), std::string::npos) << e.what();
  }
}
}  // namespace

TEST(MonodepthGraph, CountsMatchTheReferenceTable) {
  const NetworkGraph g = buildMonodepthResnet50(512, 256);
  const auto convs = g.convolutions();
  ASSERT_EQ(convs.size(), 81u);
  EXPECT_EQ(g.parameterCount(), 58452008);
  // 22.49 GMAC per 512x256 image: encoder 13.60 G + decoder 8.89 G.
  EXPECT_NEAR(double(g.multiplyAccumulates()) / 1e9, 22.49, 0.005);
  int encoder = 0;
  for (const Op* op : convs) encoder += op->name.rfind("model/encoder/", 0) == 0;
  EXPECT_EQ(encoder, 65);
}

TEST(MonodepthGraph, ScopesAndShapesFollowTensorFlowCreationOrder) {
  const NetworkGraph g = buildMonodepthResnet50(512, 256);
  using S = std::vector<std::int64_t>;
  EXPECT_EQ(weightShape(g, "model/encoder/Conv"), (S{7, 7, 3, 64}));
  EXPECT_EQ(weightShape(g, "model/encoder/Conv_1"), (S{1, 1, 64, 64}));     // b1.conv1
  EXPECT_EQ(weightShape(g, "model/encoder/Conv_3"), (S{1, 1, 64, 256}));    // b1.conv3
  EXPECT_EQ(weightShape(g, "model/encoder/Conv_8"), (S{1, 1, 256, 256}));   // b2.shortcut
  EXPECT_EQ(weightShape(g, "model/encoder/Conv_56"), (S{1, 1, 1024, 2048}));
  EXPECT_EQ(weightShape(g, "model/encoder/Conv_64"), (S{1, 1, 2048, 2048}));
  EXPECT_EQ(weightShape(g, "model/decoder/Conv"), (S{3, 3, 2048, 512}));    // upconv6
  EXPECT_EQ(weightShape(g, "model/decoder/Conv_1"), (S{3, 3, 1536, 512}));  // iconv6
  EXPECT_EQ(weightShape(g, "model/decoder/Conv_8"), (S{3, 3, 130, 64}));    // iconv3
  EXPECT_EQ(weightShape(g, "model/decoder/Conv_11"), (S{3, 3, 98, 32}));    // iconv2
  EXPECT_EQ(weightShape(g, "model/decoder/Conv_14"), (S{3, 3, 18, 16}));    // iconv1
  EXPECT_EQ(weightShape(g, "model/decoder/Conv_15"), (S{3, 3, 16, 2}));     // disp1
  EXPECT_EQ(convNamed(g, "model/encoder/Conv_4").label, "conv2.b1.shortcut");
  EXPECT_EQ(convNamed(g, "model/encoder/Conv_3").label, "conv2.b1.conv3");
  // Stride 2 in the last block of each stage, on conv2 and the shortcut.
  EXPECT_EQ(convNamed(g, "model/encoder/Conv_10").stride, 2);
  EXPECT_EQ(convNamed(g, "model/encoder/Conv_12").stride, 2);
  EXPECT_EQ(convNamed(g, "model/encoder/Conv_6").stride, 1);
  EXPECT_EQ(g.tensors[size_t(convNamed(g, "model/encoder/Conv_64").output)],
            (TensorShape{2048, 4, 8}));
  // The residual sum ends every block: conv3 adds its block's shortcut.
  const Op& conv3 = convNamed(g, "model/encoder/Conv_11");
  EXPECT_EQ(conv3.epilogue, Epilogue::ResidualElu);
  EXPECT_EQ(conv3.residual, convNamed(g, "model/encoder/Conv_12").output);
  EXPECT_EQ(convNamed(g, "model/decoder/Conv_6").epilogue, Epilogue::Sigmoid03);
}

TEST(MonodepthGraph, ConcatOrderAndHeads) {
  const NetworkGraph g = buildMonodepthResnet50(512, 256);
  const Op* concat3 = nullptr;
  for (const auto& op : g.ops)
    if (op.kind == OpKind::Concat && op.label == "concat3") concat3 = &op;
  ASSERT_NE(concat3, nullptr);
  ASSERT_EQ(concat3->inputs.size(), 3u);  // [upconv3, pool1, udisp4]
  EXPECT_EQ(g.tensor_names[size_t(concat3->inputs[0])], "upconv3");
  EXPECT_EQ(g.tensor_names[size_t(concat3->inputs[1])], "pool1");
  EXPECT_EQ(g.tensor_names[size_t(concat3->inputs[2])], "udisp4");
  EXPECT_EQ(g.tensors[size_t(g.disp1)], (TensorShape{2, 256, 512}));
  EXPECT_EQ(g.tensors[size_t(g.disp2)], (TensorShape{2, 128, 256}));
  EXPECT_EQ(g.tensors[size_t(g.disp3)], (TensorShape{2, 64, 128}));
  EXPECT_EQ(g.tensors[size_t(g.disp4)], (TensorShape{2, 32, 64}));
  // Every tensor is produced before it is read.
  std::vector<bool> ready(g.tensors.size(), false);
  ready[size_t(g.input)] = true;
  for (const auto& op : g.ops) {
    for (int t : op.inputs) EXPECT_TRUE(ready[size_t(t)]) << op.label;
    if (op.residual >= 0) {
      EXPECT_TRUE(ready[size_t(op.residual)]) << op.label;
    }
    ready[size_t(op.output)] = true;
  }
}

TEST(MonodepthGraph, AnyMultipleOf64UpTo4096ASideAnd2048x1024PixelsAndNothingElse) {
  const NetworkGraph small = buildMonodepthResnet50(128, 64);
  EXPECT_EQ(small.tensors[size_t(small.disp1)], (TensorShape{2, 64, 128}));
  EXPECT_EQ(small.parameterCount(), 58452008);  // weights do not depend on the size
  const NetworkGraph widest = buildMonodepthResnet50(4096, 64);
  EXPECT_EQ(widest.tensors[size_t(widest.disp1)], (TensorShape{2, 64, 4096}));
  EXPECT_THROW(buildMonodepthResnet50(500, 256), std::invalid_argument);
  EXPECT_THROW(buildMonodepthResnet50(512, 0), std::invalid_argument);
  // 64000x64000 ended in std::bad_alloc on the CPU path instead of naming the size.
  try {
    buildMonodepthResnet50(64000, 64000);
    ADD_FAILURE() << "64000x64000 accepted";
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("up to 4096"), std::string::npos) << e.what();
  }
  EXPECT_THROW(buildMonodepthResnet50(4160, 256), std::invalid_argument);
  // Pixels in all: 2048x1024 and 4096x512 are the largest; 4096x4096 was accepted and killed
  // for memory at 23 GB on a 24 GiB machine (the CPU twin).
  EXPECT_TRUE(isNetworkInputSize(2048, 1024));
  EXPECT_TRUE(isNetworkInputSize(4096, 512));
  EXPECT_FALSE(isNetworkInputSize(4096, 576));
  EXPECT_FALSE(isNetworkInputSize(2048, 1088));
  try {
    buildMonodepthResnet50(4096, 4096);
    ADD_FAILURE() << "4096x4096 accepted";
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("2048x1024 pixels in all"), std::string::npos) << e.what();
  }
}

TEST(NetworkWeights, RandomWeightsAreDeterministicValidAndHeScaled) {
  const NetworkGraph g = buildMonodepthResnet50(128, 64);
  const NetworkWeights a = randomWeights(g, 7), b = randomWeights(g, 7), c = randomWeights(g, 8);
  EXPECT_NO_THROW(validateWeights(a, g, "random"));
  EXPECT_EQ(a.size(), 162u);
  EXPECT_EQ(a.at("model/encoder/Conv_30/weights").values, b.at("model/encoder/Conv_30/weights").values);
  EXPECT_NE(a.at("model/encoder/Conv_30/weights").values, c.at("model/encoder/Conv_30/weights").values);
  // Standard deviation sqrt(2 / fan_in) for a 3x3x256 ELU layer.
  const auto& w = a.at("model/encoder/Conv_30/weights").values;
  double sq = 0;
  for (float v : w) sq += double(v) * v;
  EXPECT_NEAR(std::sqrt(sq / double(w.size())), std::sqrt(2.0 / (9 * 256)), 0.002);
}

TEST(NetworkWeights, SafetensorsRoundTrip) {
  const NetworkGraph g = buildMonodepthResnet50(64, 64);
  const NetworkWeights w = randomWeights(g, 3);
  TempFile f("roundtrip.safetensors");
  writeSafetensors(f.path(), w, {{"format", "pt"}});
  const NetworkWeights back = readSafetensors(f.path());
  ASSERT_EQ(back.size(), w.size());
  for (const auto& [name, t] : w) {
    ASSERT_TRUE(back.count(name)) << name;
    EXPECT_EQ(back.at(name).shape, t.shape) << name;
    EXPECT_EQ(back.at(name).values, t.values) << name;  // bit-exact
  }
  EXPECT_NO_THROW(validateWeights(back, g, f.path()));
}

TEST(NetworkWeights, HalfPrecisionIsReadAsFloat) {
  // Two F16 values: 1.0 (0x3c00) and -2.5 (0xc100), plus a subnormal (0x0001 = 2^-24).
  const std::string header =
      R"({"h":{"dtype":"F16","shape":[3],"data_offsets":[0,6]},"__metadata__":{"k":"v"}})";
  const std::string data("\x00\x3c\x00\xc1\x01\x00", 6);
  TempFile f("half.safetensors");
  writeAll(f.path(), safetensorsBytes(header, data));
  const auto w = readSafetensors(f.path());
  ASSERT_EQ(w.at("h").values.size(), 3u);
  EXPECT_EQ(w.at("h").values[0], 1.0f);
  EXPECT_EQ(w.at("h").values[1], -2.5f);
  EXPECT_EQ(w.at("h").values[2], std::ldexp(1.0f, -24));
}

TEST(NetworkWeights, MalformedFilesAreRejectedWithTheirReason) {
  const std::string ok_header = R"({"a":{"dtype":"F32","shape":[2],"data_offsets":[0,8]}})";
  const std::string data(8, '\0');
  expectRejected("abc", "8 bytes");
  expectRejected(safetensorsBytes(ok_header, data).substr(0, 8) + "{", "header length");
  expectRejected(safetensorsBytes("{not json", data), "valid JSON");
  expectRejected(safetensorsBytes(R"({"a":{"dtype":"I64","shape":[1],"data_offsets":[0,8]}})", data),
                 "F32 or F16");
  expectRejected(safetensorsBytes(R"({"a":{"dtype":"F32","shape":[3],"data_offsets":[0,8]}})", data),
                 "spanning 12 bytes");
  expectRejected(safetensorsBytes(ok_header, data.substr(0, 4)), "truncated");
  // 2^62 + 1 elements: count * 4 wraps to 4 bytes, which the offsets claim.
  expectRejected(safetensorsBytes(R"({"a":{"dtype":"F32","shape":[4611686018427387905],"data_offsets":[0,4]}})", data),
                 "fewer than 2^64 bytes");
  expectRejected(safetensorsBytes(R"({"a":{"dtype":"F32","shape":[4294967296,4294967296],"data_offsets":[0,0]}})", data),
                 "fewer than 2^64 bytes");
  expectRejected(safetensorsBytes(
                     R"({"a":{"dtype":"F32","shape":[2],"data_offsets":[0,8]},"b":{"dtype":"F32","shape":[1],"data_offsets":[4,8]}})",
                     data),
                 "non-overlapping");
  expectRejected(safetensorsBytes(R"({"a":{"dtype":"F32","shape":[2]}})", data), "data_offsets");
  // The format's rule: the tensors index the whole buffer. Bytes after the last tensor (a file
  // with something appended) and a hole between two tensors were read without a word.
  expectRejected(safetensorsBytes(ok_header, data + "tail"), "found 4 bytes after it");
  expectRejected(safetensorsBytes(
                     R"({"a":{"dtype":"F32","shape":[1],"data_offsets":[0,4]},"b":{"dtype":"F32","shape":[1],"data_offsets":[8,12]}})",
                     std::string(12, '\0')),
                 "found bytes 4 to 8 of no tensor");
  // A stream, not a file: /dev/zero was read until memory ran out.
  if (std::filesystem::exists("/dev/zero")) {
    try {
      readSafetensors("/dev/zero");
      ADD_FAILURE() << "/dev/zero accepted";
    } catch (const InputError& e) {
      EXPECT_NE(std::string(e.what()).find("/dev/zero: expected a readable safetensors weight file, found no regular file"),
                std::string::npos)
          << e.what();
    }
  }
  TempFile missing("missing.safetensors");
  EXPECT_THROW(readSafetensors(missing.path()), InputError);
}

TEST(NetworkWeights, MissingExtraAndMisShapedTensorsAreErrors) {
  const NetworkGraph g = buildMonodepthResnet50(64, 64);
  const auto expectInvalid = [&](const NetworkWeights& w, const std::string& needle) {
    try {
      validateWeights(w, g, "weights.safetensors");
      FAIL() << "accepted";
    } catch (const InputError& e) {
      EXPECT_NE(std::string(e.what()).find(needle), std::string::npos) << e.what();
    }
  };
  NetworkWeights missing = randomWeights(g, 1);
  missing.erase("model/decoder/Conv_8/biases");
  expectInvalid(missing, "model/decoder/Conv_8/biases");
  NetworkWeights extra = randomWeights(g, 1);
  extra["model/encoder/Conv/weights/Adam"] = {{1}, {0.f}};
  expectInvalid(extra, "extra tensor");
  NetworkWeights shape = randomWeights(g, 1);
  shape["model/encoder/Conv/weights"].shape = {7, 7, 64, 3};  // OIHW-like mistake
  expectInvalid(shape, "shape [7,7,3,64]");
  NetworkWeights nan = randomWeights(g, 1);
  nan["model/decoder/Conv_8/weights"].values[5] = std::numeric_limits<float>::quiet_NaN();
  expectInvalid(nan, "model/decoder/Conv_8/weights");
  expectInvalid(nan, "finite values, found nan at element 5");
  NetworkWeights inf = randomWeights(g, 1);
  inf["model/encoder/Conv/biases"].values[0] = -std::numeric_limits<float>::infinity();
  expectInvalid(inf, "found -inf at element 0");
}

TEST(TwinComparison, KnownAnswersNonFiniteValuesAndSizes) {
  // ||(0.3, 0, -0.4)|| / ||(1, 2, 2)|| = 0.5 / 3.
  const std::vector<float> twin{1.0f, 2.0f, 2.0f};
  TwinComparison c = compareWithTwin({1.3f, 2.0f, 1.6f}, twin);
  EXPECT_EQ(c.elements, 3u);
  EXPECT_NEAR(c.rel_l2, 0.5 / 3.0, 1e-7);
  EXPECT_NEAR(c.max_abs, 0.4, 1e-7);
  EXPECT_FALSE(c.passed());
  EXPECT_TRUE(c.passed(0.2));
  // Rounding-sized differences pass at the network tests' tolerance.
  EXPECT_TRUE(compareWithTwin({1.0f + 1e-6f, 2.0f, 2.0f - 1e-6f}, twin).passed());
  // A value no shader wrote stays NaN from the poisoning: counted, and it fails the check
  // even though the other values agree exactly.
  c = compareWithTwin({1.0f, std::numeric_limits<float>::quiet_NaN(), 2.0f}, twin);
  EXPECT_EQ(c.non_finite, 1u);
  EXPECT_EQ(c.rel_l2, 0.0);
  EXPECT_FALSE(c.passed());
  EXPECT_FALSE(compareWithTwin({1.0f, std::numeric_limits<float>::infinity(), 2.0f}, twin).passed());
  c = compareWithTwin({1.0f, 2.0f}, twin);
  EXPECT_TRUE(c.size_mismatch);
  EXPECT_FALSE(c.passed(1e9));
  EXPECT_TRUE(compareWithTwin({0.0f, 0.0f}, {0.0f, 0.0f}).passed());
  EXPECT_FALSE(compareWithTwin({0.0f, 1e-3f}, {0.0f, 0.0f}).passed(1e9));
}

TEST(DisparityToDepth, KnownAnswersAndFocalScaling) {
  const CameraWidthScale kitti{718.856, 1241};
  // KITTI 00-02: depth = 0.54 * 718.856 / (1241 * disp) = 0.3128 / disp.
  EXPECT_NEAR(depthFromDisparity(0.1, kitti), 0.54 * 718.856 / 124.1, 1e-12);
  EXPECT_NEAR(depthFromDisparity(0.01, kitti), 31.28, 0.01);
  // Paper eq. 6: a camera with twice the focal length (at the same width) sees everything
  // twice as far.
  EXPECT_NEAR(depthFromDisparity(0.02, {2 * 718.856, 1241}) / depthFromDisparity(0.02, kitti), 2.0,
              1e-12);
  // The same camera at half the resolution (focal length and width halved) is the same camera.
  EXPECT_NEAR(depthFromDisparity(0.02, {718.856 / 2, 1241.0 / 2}), depthFromDisparity(0.02, kitti),
              1e-12);
  // Clamped to [1e-3, 80] m; zero or negative disparity is "far"; NaN is no depth, not a depth.
  EXPECT_EQ(depthFromDisparity(1e-6, kitti), 80.0);
  EXPECT_EQ(depthFromDisparity(0.0, kitti), 80.0);
  EXPECT_EQ(depthFromDisparity(-0.1, kitti), 80.0);
  EXPECT_TRUE(std::isnan(depthFromDisparity(std::nan(""), kitti)));
  EXPECT_EQ(depthFromDisparity(1e6, kitti), 1e-3);
  std::vector<float> map{0.1f, 0.05f};
  disparityToDepth(map, {707.0912, 1226});  // KITTI 04-12
  EXPECT_NEAR(map[1], 0.54 * 707.0912 / (1226 * 0.05), 1e-5);
}
