#pragma once
// The single-image depth predictor behind the mapper's CNN prior (DESIGN.md, "The depth
// predictor interface"). Backends: vulkan and cpu (the network, issue 4), files (offline maps,
// SEQ/depth), simulated (ground truth degraded like a CNN) and gt (ground truth as is).
#include <memory>
#include <string>

#include <opencv2/core.hpp>

#include "cnnsvo/geometry/pinhole_camera.hpp"

namespace cnnsvo::depth {

// What a backend may need besides the image. The pipeline fills it from the dataset frame.
struct FrameContext {
  int frame_index = 0;
  cv::Mat ground_truth_depth;  // CV_32FC1 z-depth [m], NaN = none (simulated, gt)
  cv::Mat file_depth;          // CV_32FC1 z-depth [m] read from SEQ/depth (files)
  std::string source;          // where the frame came from, for messages
  cv::Mat color;               // CV_8UC3 BGR of the frame when the source is colour: the
                               // network (trained on colour) reads it instead of the grey image
  std::string depth_path;      // the depth map's file, or the files looked for (files), for messages
};

// None: a run that asks no depth (the SVO prior with SVO's KLT first map).
enum class DepthBackend { Vulkan, Cpu, Files, Simulated, GroundTruth, None };
// "vulkan", "cpu", "files", "simulated", "gt", "none"; throws InputError otherwise.
DepthBackend parseDepthBackend(const std::string& name);
std::string backendName(DepthBackend backend);

class DepthPredictor {
 public:
  virtual ~DepthPredictor() = default;
  // One line for logs and reports; simulated and gt say so.
  virtual std::string describe() const = 0;
  // True for simulated and gt: results must be labelled as not coming from a network.
  virtual bool fromGroundTruth() const = 0;
  // z-depth in metres at the camera's size (CV_32FC1), NaN where there is none. Throws
  // InputError when the frame lacks what the backend needs (e.g. no ground-truth depth).
  virtual cv::Mat predict(const cv::Mat& image, const geometry::PinholeCamera& camera,
                          const FrameContext& frame) = 0;
};

// gt: the ground-truth depth map as is.
std::unique_ptr<DepthPredictor> makeGroundTruthDepth();
// files: the frame's depth map from SEQ/depth (or --depth-dir) as is.
std::unique_ptr<DepthPredictor> makeFileDepth();
// none: for a run that never asks (predict() is a logic error).
std::unique_ptr<DepthPredictor> makeNoDepth();

}  // namespace cnnsvo::depth
