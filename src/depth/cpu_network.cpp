#include "cnnsvo/depth/cpu_network.hpp"

#include <algorithm>
#include <chrono>
#include <limits>
#include <stdexcept>

#include "kernels/maxpool.hpp"
#include "kernels/upsample.hpp"

namespace cnnsvo::depth {

namespace {
// Channels [offset, offset + shape.channels) of `storage`, as a tensor of its own.
kernels::Tensor copySlice(const kernels::Tensor& storage, int offset, const TensorShape& shape) {
  kernels::Tensor t(shape.channels, shape.height, shape.width);
  const float* src = storage.data.data() + storage.index(offset, 0, 0);
  std::copy(src, src + t.size(), t.data.begin());
  return t;
}
}  // namespace

CpuDisparityNetwork::CpuDisparityNetwork(NetworkGraph graph, const NetworkWeights& weights,
                                         const std::string& source)
    : graph_(std::move(graph)), placement_(placeTensors(graph_)) {
  validateWeights(weights, graph_, source);
  weights_.resize(graph_.ops.size());
  for (size_t i = 0; i < graph_.ops.size(); ++i)
    if (graph_.ops[i].kind == OpKind::Conv)
      weights_[i] = convolutionWeights(graph_.ops[i], graph_, weights);
  storage_.resize(graph_.tensors.size());
  for (size_t t = 0; t < graph_.tensors.size(); ++t)
    if (placement_[t].isStorage(int(t))) {
      const TensorShape& s = graph_.tensors[t];
      storage_[t] = kernels::Tensor(s.channels, s.height, s.width);
    }
}

std::string CpuDisparityNetwork::describe() const {
  return "monodepth ResNet50 on the CPU (kernels twin, one thread)";
}
int CpuDisparityNetwork::inputWidth() const { return graph_.tensors[size_t(graph_.input)].width; }
int CpuDisparityNetwork::inputHeight() const { return graph_.tensors[size_t(graph_.input)].height; }

std::vector<float> CpuDisparityNetwork::disparity(const std::vector<float>& rgb) {
  run(rgb);
  const kernels::Tensor& disp1 = storage_[size_t(placement_[size_t(graph_.disp1)].storage)];
  const size_t offset = disp1.index(placement_[size_t(graph_.disp1)].channel_offset, 0, 0);
  return {disp1.data.begin() + std::ptrdiff_t(offset),
          disp1.data.begin() + std::ptrdiff_t(offset + disp1.plane())};
}

void CpuDisparityNetwork::run(const std::vector<float>& rgb) {
  kernels::Tensor& in = storage_[size_t(graph_.input)];
  if (rgb.size() != in.size())
    throw std::invalid_argument("CpuDisparityNetwork: input has " + std::to_string(rgb.size()) +
                                " values, expected 3 x " + std::to_string(inputHeight()) + " x " +
                                std::to_string(inputWidth()));
  for (auto& s : storage_)
    std::fill(s.data.begin(), s.data.end(), std::numeric_limits<float>::quiet_NaN());
  in.data = rgb;
  timings_.clear();
  for (const Op* op : executedOps(graph_)) {
    const auto t0 = std::chrono::steady_clock::now();
    runOp(*op);
    const double ms =
        std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();
    timings_.push_back({timingName(*op), ms, opFlops(*op, graph_)});
  }
}

const kernels::Tensor& CpuDisparityNetwork::input(int id, kernels::Tensor& scratch) const {
  const TensorPlacement& p = placement_[size_t(id)];
  if (p.isStorage(id)) return storage_[size_t(id)];
  scratch = copySlice(storage_[size_t(p.storage)], p.channel_offset, graph_.tensors[size_t(id)]);
  return scratch;
}

void CpuDisparityNetwork::runOp(const Op& op) {
  const TensorPlacement& out = placement_[size_t(op.output)];
  kernels::Tensor& dst = storage_[size_t(out.storage)];
  kernels::Tensor in_scratch, res_scratch;
  const kernels::Tensor& in = input(op.inputs.front(), in_scratch);
  switch (op.kind) {
    case OpKind::Conv: {
      const kernels::Tensor* residual =
          op.residual >= 0 ? &input(op.residual, res_scratch) : nullptr;
      const size_t i = size_t(&op - graph_.ops.data());
      kernels::conv2d(in, weights_[i], op.stride, op.epilogue, residual, dst, out.channel_offset);
      break;
    }
    case OpKind::MaxPool:
      kernels::maxpool3x3s2(in, dst, out.channel_offset);
      break;
    case OpKind::UpsampleNearest:
      kernels::upsampleNearest2x(in, dst, out.channel_offset);
      break;
    case OpKind::Concat:
      break;  // free: the inputs were written into their slices
  }
}

kernels::Tensor CpuDisparityNetwork::tensor(int id) const {
  if (id < 0 || size_t(id) >= graph_.tensors.size())
    throw std::out_of_range("CpuDisparityNetwork::tensor: no tensor " + std::to_string(id));
  const TensorPlacement& p = placement_[size_t(id)];
  return copySlice(storage_[size_t(p.storage)], p.channel_offset, graph_.tensors[size_t(id)]);
}

kernels::Tensor CpuDisparityNetwork::tensor(const std::string& name) const {
  const auto& names = graph_.tensor_names;
  const auto it = std::find(names.begin(), names.end(), name);
  if (it == names.end()) throw std::out_of_range("CpuDisparityNetwork: no tensor named " + name);
  return tensor(int(it - names.begin()));
}

}  // namespace cnnsvo::depth
