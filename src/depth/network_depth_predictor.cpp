#include "cnnsvo/depth/network_depth_predictor.hpp"

#include <algorithm>
#include <cmath>
#include <opencv2/core.hpp>
#include <opencv2/imgproc.hpp>

#include "cnnsvo/error.hpp"

namespace cnnsvo::depth {

kernels::ImageU8View imageView(const cv::Mat& image) {
  if (image.empty() || image.depth() != CV_8U || (image.channels() != 1 && image.channels() != 3))
    throw InputError("network input", "image", "an 8-bit grey or BGR image");
  return kernels::ImageU8View{image.data, image.cols, image.rows, image.step[0],
                              image.channels() == 1 ? kernels::PixelOrder::Grey
                                                    : kernels::PixelOrder::Bgr};
}

cv::Mat postProcessDisparity(const cv::Mat& d0, const cv::Mat& d1_mirrored) {
  CV_Assert(d0.type() == CV_32FC1 && d1_mirrored.size() == d0.size() &&
            d1_mirrored.type() == CV_32FC1);
  cv::Mat d1;
  cv::flip(d1_mirrored, d1, 1);
  const int w = d0.cols;
  cv::Mat out(d0.size(), CV_32FC1);
  for (int x = 0; x < w; ++x) {
    const double l = w > 1 ? double(x) / (w - 1) : 0.0;  // numpy linspace(0, 1, w)
    const double r = w > 1 ? double(w - 1 - x) / (w - 1) : 0.0;
    const double l_mask = 1.0 - std::clamp(20.0 * (l - 0.05), 0.0, 1.0);
    const double r_mask = 1.0 - std::clamp(20.0 * (r - 0.05), 0.0, 1.0);  // fliplr(l_mask)
    for (int y = 0; y < d0.rows; ++y) {
      const double a = d0.at<float>(y, x), b = d1.at<float>(y, x);
      out.at<float>(y, x) =
          float(r_mask * a + l_mask * b + (1.0 - l_mask - r_mask) * 0.5 * (a + b));
    }
  }
  return out;
}

NetworkDepthPredictor::NetworkDepthPredictor(std::unique_ptr<DisparityNetwork> network,
                                             NetworkPredictorOptions options)
    : network_(std::move(network)), options_(options) {}

std::string NetworkDepthPredictor::describe() const {
  return network_->describe() + ", input " + std::to_string(network_->inputWidth()) + "x" +
         std::to_string(network_->inputHeight()) +
         (options_.resize == kernels::ResizeFilter::Area ? " (area resize)" : " (bilinear resize)") +
         (options_.flip ? ", flip post-processing" : "");
}

cv::Mat NetworkDepthPredictor::runOnce(const cv::Mat& image) {
  const int w = network_->inputWidth(), h = network_->inputHeight();
  std::vector<float> disp = network_->disparityFromImage(imageView(image), options_.resize);
  if (disp.size() != size_t(w) * h)
    throw std::runtime_error("depth network returned " + std::to_string(disp.size()) +
                             " disparities for a " + std::to_string(w) + "x" +
                             std::to_string(h) + " input");
  // The weights are checked finite when loaded, and 0.3 * sigmoid is finite: a NaN here is a
  // broken device or shader, which must fail the prediction (the keyframe then takes the SVO
  // prior and the run reports it), not read as depth.
  const auto non_finite = std::count_if(disp.begin(), disp.end(), [](float v) { return !std::isfinite(v); });
  if (non_finite > 0)
    throw std::runtime_error("depth network (" + network_->describe() + ") returned " +
                             std::to_string(non_finite) + " non-finite disparities of " +
                             std::to_string(disp.size()));
  return cv::Mat(h, w, CV_32FC1, disp.data()).clone();
}

cv::Mat NetworkDepthPredictor::predict(const cv::Mat& image, const geometry::PinholeCamera& camera,
                                       const FrameContext& frame) {
  const cv::Mat& input = frame.color.empty() ? image : frame.color;
  cv::Mat disparity = runOnce(input);
  if (options_.flip) {
    cv::Mat mirrored;
    cv::flip(input, mirrored, 1);
    disparity = postProcessDisparity(disparity, runOnce(mirrored));
  }
  last_disparity_ = disparity;
  // Disparity is a fraction of the width at any resolution, so it is resized as is.
  cv::Mat at_camera;
  cv::resize(disparity, at_camera, cv::Size(camera.width(), camera.height()), 0, 0,
             cv::INTER_LINEAR);
  const CameraWidthScale scale{camera.fx(), double(camera.width())};
  for (int y = 0; y < at_camera.rows; ++y)
    for (int x = 0; x < at_camera.cols; ++x) {
      float& v = at_camera.at<float>(y, x);
      v = float(depthFromDisparity(v, scale, options_.training, options_.clamp));
    }
  return at_camera;
}

}  // namespace cnnsvo::depth
