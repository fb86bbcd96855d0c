#pragma once
// The monodepth ResNet50 encoder-decoder as a graph of tensors and operations, independent of
// where it runs (the Vulkan executor and the CPU twin both walk it). Standard library only:
// this is part of the network core that must run on a machine with nothing but Vulkan.
//
// Facts (../shared/reference/cnnsvo_svo_monodepth.md section 3): explicit zero padding
// (k - 1) / 2 then a VALID convolution; max-pool 3x3 stride 2 over a zero-padded input; every
// residual block has a 1x1 projection shortcut and the stride-2 block is the last of each stage;
// nearest-neighbour x2 upsampling then a 3x3 conv; disparity heads 0.3 * sigmoid, 2 channels,
// the coarse ones upsampled into the next decoder level; concatenation order as in TF.
#include <cstdint>
#include <string>
#include <vector>

#include "kernels/conv2d.hpp"

namespace cnnsvo::depth {

// Tensors are single images, float32, laid out channels x height x width (NCHW, N = 1).
struct TensorShape {
  int channels = 0, height = 0, width = 0;
  std::int64_t elements() const { return std::int64_t(channels) * height * width; }
  bool operator==(const TensorShape&) const = default;
};

enum class OpKind { Conv, MaxPool, UpsampleNearest, Concat };
// What a convolution does after the bias (kernels/conv2d.hpp): nothing, ELU, 0.3 * sigmoid
// (disparity heads), or add a residual tensor then ELU (the end of a residual block).
using kernels::Epilogue;

struct Op {
  OpKind kind = OpKind::Conv;
  std::string name;         // Conv: the TF variable scope, e.g. "model/encoder/Conv_3"
  std::string label;        // human-readable role, e.g. "conv2.b1.conv3" or "iconv4"
  std::vector<int> inputs;  // tensor ids; Concat: in concatenation order
  int output = -1;
  int residual = -1;        // Conv with Epilogue::ResidualElu: the tensor added
  int kernel = 0, stride = 1;  // Conv and MaxPool
  Epilogue epilogue = Epilogue::None;

  // Conv weights, TF layout HWIO [kernel, kernel, in_channels, out_channels], and biases.
  std::vector<std::int64_t> weightShape(const std::vector<TensorShape>& tensors) const;
};

struct NetworkGraph {
  std::vector<TensorShape> tensors;
  std::vector<std::string> tensor_names;
  std::vector<Op> ops;  // in execution order
  int input = -1;       // 3 x H x W, RGB in [0, 1]
  int disp1 = -1, disp2 = -1, disp3 = -1, disp4 = -1;  // 2-channel disparity heads

  std::vector<const Op*> convolutions() const;
  std::int64_t parameterCount() const;
  std::int64_t multiplyAccumulates() const;  // convolutions only, as the reference table
};

// Whether the network takes an input of width x height: positive multiples of 64 (its five
// stride-2 stages and the decoder's skips must meet), up to 4096 a side and 2048x1024 pixels.
bool isNetworkInputSize(int width, int height);
// InputError naming `source` (the option or key that gave the size) unless it is one.
void requireNetworkInputSize(int width, int height, const std::string& source);

// The graph for an input of width x height; both must be positive multiples of 64
// (std::invalid_argument otherwise, naming the size).
NetworkGraph buildMonodepthResnet50(int width, int height);

}  // namespace cnnsvo::depth
