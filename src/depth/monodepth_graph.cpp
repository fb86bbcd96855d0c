#include "cnnsvo/depth/monodepth_graph.hpp"

#include <stdexcept>

#include "cnnsvo/error.hpp"

namespace cnnsvo::depth {

std::vector<std::int64_t> Op::weightShape(const std::vector<TensorShape>& tensors) const {
  int in_channels = 0;
  for (int t : inputs) in_channels += tensors[size_t(t)].channels;
  return {kernel, kernel, in_channels, tensors[size_t(output)].channels};
}

std::vector<const Op*> NetworkGraph::convolutions() const {
  std::vector<const Op*> convs;
  for (const auto& op : ops)
    if (op.kind == OpKind::Conv) convs.push_back(&op);
  return convs;
}

std::int64_t NetworkGraph::parameterCount() const {
  std::int64_t n = 0;
  for (const Op* op : convolutions()) {
    const auto w = op->weightShape(tensors);
    n += w[0] * w[1] * w[2] * w[3] + w[3];
  }
  return n;
}

std::int64_t NetworkGraph::multiplyAccumulates() const {
  std::int64_t n = 0;
  for (const Op* op : convolutions()) {
    const auto w = op->weightShape(tensors);
    const TensorShape& out = tensors[size_t(op->output)];
    n += std::int64_t(out.height) * out.width * w[0] * w[1] * w[2] * w[3];
  }
  return n;
}

namespace {
// Builds the graph in TF's creation order, so that the n-th convolution of a scope gets the
// name slim gave it: Conv, Conv_1, Conv_2, ...
class GraphBuilder {
 public:
  NetworkGraph graph;

  int tensor(const std::string& name, TensorShape shape) {
    graph.tensors.push_back(shape);
    graph.tensor_names.push_back(name);
    return int(graph.tensors.size()) - 1;
  }
  const TensorShape& shape(int t) const { return graph.tensors[size_t(t)]; }

  void beginScope(const std::string& scope) {
    scope_ = scope;
    conv_count_ = 0;
  }

  // The next convolution name of the scope, in TF's creation order.
  std::string nextConvName() {
    const std::string name =
        scope_ + "/Conv" + (conv_count_ ? "_" + std::to_string(conv_count_) : "");
    ++conv_count_;
    return name;
  }

  int conv(const std::string& name, const std::string& label, std::vector<int> inputs,
           int channels, int kernel, int stride, Epilogue epilogue, int residual = -1) {
    const TensorShape& in = shape(inputs.front());
    const int out = tensor(label, {channels, kernels::convOutputSize(in.height, kernel, stride),
                                   kernels::convOutputSize(in.width, kernel, stride)});
    graph.ops.push_back(
        {OpKind::Conv, name, label, std::move(inputs), out, residual, kernel, stride, epilogue});
    return out;
  }

  // A convolution named in creation order.
  int conv(const std::string& label, std::vector<int> inputs, int channels, int kernel,
           int stride, Epilogue epilogue) {
    return conv(nextConvName(), label, std::move(inputs), channels, kernel, stride, epilogue);
  }

  int maxpool(const std::string& label, int input) {
    const TensorShape& in = shape(input);
    const int out = tensor(label, {in.channels, kernels::convOutputSize(in.height, 3, 2),
                                   kernels::convOutputSize(in.width, 3, 2)});
    graph.ops.push_back({OpKind::MaxPool, "", label, {input}, out, -1, 3, 2, Epilogue::None});
    return out;
  }

  int upsample(const std::string& label, int input) {
    const TensorShape& in = shape(input);
    const int out = tensor(label, {in.channels, 2 * in.height, 2 * in.width});
    graph.ops.push_back(
        {OpKind::UpsampleNearest, "", label, {input}, out, -1, 0, 1, Epilogue::None});
    return out;
  }

  int concat(const std::string& label, std::vector<int> inputs) {
    TensorShape s = shape(inputs.front());
    s.channels = 0;
    for (int t : inputs) s.channels += shape(t).channels;
    const int out = tensor(label, s);
    graph.ops.push_back({OpKind::Concat, "", label, std::move(inputs), out, -1, 0, 1,
                         Epilogue::None});
    return out;
  }

  // resconv: 1x1 (ELU), 3x3 stride s (ELU), 1x1 to 4n; a 1x1 stride-s projection shortcut of
  // the input (always present, see the header); ELU of the sum. TF creates conv1, conv2, conv3,
  // then the shortcut; here the shortcut runs before conv3 so that conv3 adds it in its epilogue.
  int resconv(const std::string& label, int x, int n, int stride) {
    const int c1 = conv(label + ".conv1", {x}, n, 1, 1, Epilogue::Elu);
    const int c2 = conv(label + ".conv2", {c1}, n, 3, stride, Epilogue::Elu);
    const std::string conv3_name = nextConvName();
    const std::string shortcut_name = nextConvName();
    const int shortcut = conv(shortcut_name, label + ".shortcut", {x}, 4 * n, 1, stride,
                              Epilogue::None);
    return conv(conv3_name, label + ".conv3", {c2}, 4 * n, 1, 1, Epilogue::ResidualElu,
                shortcut);
  }

  int resblock(const std::string& label, int x, int n, int blocks) {
    for (int b = 1; b <= blocks; ++b)
      x = resconv(label + ".b" + std::to_string(b), x, n, b == blocks ? 2 : 1);
    return x;
  }

  int upconv(const std::string& label, int x, int channels) {
    return conv(label, {upsample(label + ".up", x)}, channels, 3, 1, Epilogue::Elu);
  }

 private:
  std::string scope_;
  int conv_count_ = 0;
};
}  // namespace

constexpr const char* kInputSizeRule =
    "positive multiples of 64 up to 4096 a side and 2048x1024 pixels in all (e.g. 512x256)";

bool isNetworkInputSize(int width, int height) {
  // Up to 4096 a side and 16 times the 512x256 the network is for, far past any camera it is
  // for: its memory grows with the pixels (0.7 GiB at 512x256 on the device, so about 11 GiB at
  // 2048x1024), and 4096x4096 was killed for memory on a 24 GiB machine instead of a message.
  constexpr long kMaxPixels = 2048L * 1024L;
  return width > 0 && height > 0 && width % 64 == 0 && height % 64 == 0 && width <= 4096 && height <= 4096 &&
         long(width) * long(height) <= kMaxPixels;
}

void requireNetworkInputSize(int width, int height, const std::string& source) {
  if (!isNetworkInputSize(width, height))
    throw InputError(source, std::to_string(width) + "x" + std::to_string(height), kInputSizeRule);
}

NetworkGraph buildMonodepthResnet50(int width, int height) {
  if (!isNetworkInputSize(width, height))
    throw std::invalid_argument("network input size " + std::to_string(width) + "x" +
                                std::to_string(height) + ": expected " + kInputSizeRule);
  GraphBuilder g;
  const int x = g.tensor("input", {3, height, width});
  g.graph.input = x;

  g.beginScope("model/encoder");
  const int conv1 = g.conv("conv1", {x}, 64, 7, 2, Epilogue::Elu);
  const int pool1 = g.maxpool("pool1", conv1);
  const int conv2 = g.resblock("conv2", pool1, 64, 3);
  const int conv3 = g.resblock("conv3", conv2, 128, 4);
  const int conv4 = g.resblock("conv4", conv3, 256, 6);
  const int conv5 = g.resblock("conv5", conv4, 512, 3);

  g.beginScope("model/decoder");
  const auto head = [&](const std::string& label, int in) {
    return g.conv(label, {in}, 2, 3, 1, Epilogue::Sigmoid03);
  };
  const int upconv6 = g.upconv("upconv6", conv5, 512);
  const int iconv6 = g.conv("iconv6", {g.concat("concat6", {upconv6, conv4})}, 512, 3, 1, Epilogue::Elu);
  const int upconv5 = g.upconv("upconv5", iconv6, 256);
  const int iconv5 = g.conv("iconv5", {g.concat("concat5", {upconv5, conv3})}, 256, 3, 1, Epilogue::Elu);
  const int upconv4 = g.upconv("upconv4", iconv5, 128);
  const int iconv4 = g.conv("iconv4", {g.concat("concat4", {upconv4, conv2})}, 128, 3, 1, Epilogue::Elu);
  const int disp4 = head("disp4", iconv4);
  const int udisp4 = g.upsample("udisp4", disp4);
  const int upconv3 = g.upconv("upconv3", iconv4, 64);
  const int iconv3 =
      g.conv("iconv3", {g.concat("concat3", {upconv3, pool1, udisp4})}, 64, 3, 1, Epilogue::Elu);
  const int disp3 = head("disp3", iconv3);
  const int udisp3 = g.upsample("udisp3", disp3);
  const int upconv2 = g.upconv("upconv2", iconv3, 32);
  const int iconv2 =
      g.conv("iconv2", {g.concat("concat2", {upconv2, conv1, udisp3})}, 32, 3, 1, Epilogue::Elu);
  const int disp2 = head("disp2", iconv2);
  const int udisp2 = g.upsample("udisp2", disp2);
  const int upconv1 = g.upconv("upconv1", iconv2, 16);
  const int iconv1 = g.conv("iconv1", {g.concat("concat1", {upconv1, udisp2})}, 16, 3, 1, Epilogue::Elu);
  const int disp1 = head("disp1", iconv1);

  g.graph.disp1 = disp1;
  g.graph.disp2 = disp2;
  g.graph.disp3 = disp3;
  g.graph.disp4 = disp4;
  return g.graph;
}

}  // namespace cnnsvo::depth
