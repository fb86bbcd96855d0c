#pragma once
// The adaptor between camera images and the depth network (backends vulkan and cpu):
// camera image of any size -> RGB float [0, 1] at the network size (bilinear, or area) ->
// network -> channel 0 of disp1 (a fraction of the image width) -> optional flip
// post-processing -> resized back to the camera size (bilinear, on disparity) -> metric
// z-depth d = baseline * f_current / (W_current * disp) (disparity_to_depth.hpp).
#include <memory>
#include <vector>

#include "cnnsvo/depth/depth_predictor.hpp"
#include "cnnsvo/depth/disparity_network.hpp"
#include "cnnsvo/depth/disparity_to_depth.hpp"

namespace cnnsvo::depth {

struct NetworkPredictorOptions {
  kernels::ResizeFilter resize = kernels::ResizeFilter::Bilinear;
  bool flip = false;  // monodepth's post_process_disparity: also run the mirrored image
  NetworkTraining training;
  DepthClamp clamp;
};

// An 8-bit grey or BGR (OpenCV's colour order) image as the network's input preparation reads
// it (kernels/input_prep.hpp). InputError for any other type.
kernels::ImageU8View imageView(const cv::Mat& image);

// monodepth's post_process_disparity: d0 from the image, d1_mirrored from the mirrored image
// (as the network returned it, i.e. still mirrored); blends the two with ramps over the outer
// 5-10 % of the width so that each border uses the prediction without disocclusion artefacts.
cv::Mat postProcessDisparity(const cv::Mat& d0, const cv::Mat& d1_mirrored);

class NetworkDepthPredictor : public DepthPredictor {
 public:
  NetworkDepthPredictor(std::unique_ptr<DisparityNetwork> network, NetworkPredictorOptions options);
  std::string describe() const override;
  bool fromGroundTruth() const override { return false; }
  cv::Mat predict(const cv::Mat& image, const geometry::PinholeCamera& camera,
                  const FrameContext& frame) override;

  // The disparity at the network size of the last predict() (CV_32FC1), for tools.
  const cv::Mat& lastDisparity() const { return last_disparity_; }

 private:
  cv::Mat runOnce(const cv::Mat& image);

  std::unique_ptr<DisparityNetwork> network_;
  NetworkPredictorOptions options_;
  cv::Mat last_disparity_;
};

}  // namespace cnnsvo::depth
