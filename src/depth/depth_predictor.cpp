#include "cnnsvo/depth/depth_predictor.hpp"

#include <stdexcept>

#include "cnnsvo/error.hpp"
#include "frame_depth.hpp"

namespace cnnsvo::depth {

DepthBackend parseDepthBackend(const std::string& name) {
  if (name == "vulkan") return DepthBackend::Vulkan;
  if (name == "cpu") return DepthBackend::Cpu;
  if (name == "files") return DepthBackend::Files;
  if (name == "simulated") return DepthBackend::Simulated;
  if (name == "gt") return DepthBackend::GroundTruth;
  if (name == "none") return DepthBackend::None;
  throw InputError("--depth", name, "one of vulkan, cpu, files, simulated, gt, none");
}

namespace detail {
// Checks a depth map handed in by the pipeline against the camera.
const cv::Mat& requireDepth(const cv::Mat& depth, const geometry::PinholeCamera& camera,
                            const FrameContext& frame, const std::string& what,
                            const std::string& where, const std::string& file) {
  if (depth.empty())  // named by the file it was looked for in, where the dataset knows it
    throw InputError(file.empty() ? frame.source : file,
                     what + " of frame " + std::to_string(frame.frame_index), "a depth map in " + where);
  if (depth.type() != CV_32FC1 || depth.cols != camera.width() || depth.rows != camera.height())
    throw InputError(frame.source, what + " of frame " + std::to_string(frame.frame_index),
                     "a CV_32FC1 map of the camera size " + std::to_string(camera.width()) + "x" +
                         std::to_string(camera.height()));
  // NaN marks missing pixels and compares false: a map without one positive depth cannot seed a
  // point, so the run would never initialize.
  if (cv::countNonZero(depth > 0) == 0)
    throw InputError(frame.source, what + " of frame " + std::to_string(frame.frame_index),
                     "at least one finite positive depth in metres (all pixels are missing)");
  return depth;
}

}  // namespace detail

std::string backendName(DepthBackend backend) {
  switch (backend) {
    case DepthBackend::Vulkan: return "vulkan";
    case DepthBackend::Cpu: return "cpu";
    case DepthBackend::Files: return "files";
    case DepthBackend::Simulated: return "simulated";
    case DepthBackend::GroundTruth: return "gt";
    case DepthBackend::None: return "none";
  }
  return "?";
}

namespace {
using detail::requireDepth;

class GroundTruthDepth : public DepthPredictor {
 public:
  std::string describe() const override { return "gt (ground-truth depth, not a network)"; }
  bool fromGroundTruth() const override { return true; }
  cv::Mat predict(const cv::Mat&, const geometry::PinholeCamera& camera,
                  const FrameContext& frame) override {
    return requireDepth(frame.ground_truth_depth, camera, frame, "ground-truth depth",
                        "SEQ/depth_gt")
        .clone();
  }
};

class FileDepth : public DepthPredictor {
 public:
  std::string describe() const override { return "files (precomputed depth maps)"; }
  bool fromGroundTruth() const override { return false; }
  cv::Mat predict(const cv::Mat&, const geometry::PinholeCamera& camera,
                  const FrameContext& frame) override {
    return requireDepth(frame.file_depth, camera, frame, "depth map",
                        "SEQ/depth or --depth-dir (depth_N.npy or %06d.png, N the image's number)",
                        frame.depth_path)
        .clone();
  }
};

class NoDepth : public DepthPredictor {
 public:
  std::string describe() const override { return "none (the SVO prior and the KLT first map use no depth)"; }
  bool fromGroundTruth() const override { return false; }
  cv::Mat predict(const cv::Mat&, const geometry::PinholeCamera&, const FrameContext& frame) override {
    throw std::logic_error("frame " + std::to_string(frame.frame_index) + ": a depth prior was asked of --depth none");
  }
};
}  // namespace

std::unique_ptr<DepthPredictor> makeGroundTruthDepth() { return std::make_unique<GroundTruthDepth>(); }
std::unique_ptr<DepthPredictor> makeFileDepth() { return std::make_unique<FileDepth>(); }
std::unique_ptr<DepthPredictor> makeNoDepth() { return std::make_unique<NoDepth>(); }

}  // namespace cnnsvo::depth
