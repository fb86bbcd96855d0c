#include "cnnsvo/depth/simulated_depth.hpp"

#include <cmath>
#include <opencv2/imgproc.hpp>
#include <random>
#include <sstream>

#include "cnnsvo/error.hpp"
#include "frame_depth.hpp"

namespace cnnsvo::depth {

namespace {
void requireOption(bool ok, const std::string& name, const std::string& expected) {
  if (!ok) throw InputError("simulated depth options", name, expected);
}

// One generator per (seed, frame, purpose): frames are independent of the order they are
// predicted in, and the field and the noise do not share draws.
std::mt19937 generatorFor(std::uint32_t seed, int frame_index, std::uint32_t purpose) {
  std::seed_seq seq{seed, static_cast<std::uint32_t>(frame_index), purpose};
  return std::mt19937(seq);
}

// Smooth zero-mean field of standard deviation sigma at size (w, h).
cv::Mat lowFrequencyField(int w, int h, int cell, double sigma, std::mt19937 rng) {
  const int gw = w / cell + 3, gh = h / cell + 3;  // nodes beyond the border on both sides
  cv::Mat grid(gh, gw, CV_32FC1);
  std::normal_distribution<double> normal(0.0, 1.0);
  for (int y = 0; y < gh; ++y)
    for (int x = 0; x < gw; ++x) grid.at<float>(y, x) = float(normal(rng));
  cv::Mat up;
  cv::resize(grid, up, cv::Size(gw * cell, gh * cell), 0, 0, cv::INTER_CUBIC);
  cv::Mat field = up(cv::Rect(cell, cell, w, h)).clone();
  cv::Scalar mean, stddev;
  cv::meanStdDev(field, mean, stddev);
  if (stddev[0] <= 0) return cv::Mat::zeros(h, w, CV_32FC1);
  field = (field - mean[0]) * (sigma / stddev[0]);
  return field;
}
}  // namespace

SimulatedDepthPredictor::SimulatedDepthPredictor(SimulatedDepthOptions o) : options_(o) {
  requireOption(std::isfinite(o.scale) && o.scale > 0, "scale", "a positive factor");
  requireOption(o.lowfreq_sigma >= 0, "lowfreq_sigma", "a non-negative standard deviation");
  requireOption(o.lowfreq_cell_px >= 2, "lowfreq_cell_px", "at least 2 pixels");
  requireOption(o.noise_sigma >= 0, "noise_sigma", "a non-negative standard deviation");
  requireOption(o.edge_blur_px >= 0, "edge_blur_px", "a non-negative blur radius");
  requireOption(o.min_depth > 0 && o.max_depth > o.min_depth, "min_depth/max_depth",
                "0 < min_depth < max_depth");
}

std::string SimulatedDepthPredictor::describe() const {
  std::ostringstream s;
  s << "simulated (ground truth degraded like a CNN, not a network: scale " << options_.scale
    << ", low-frequency sigma " << options_.lowfreq_sigma << " per " << options_.lowfreq_cell_px
    << " px, noise sigma " << options_.noise_sigma << ", edge blur " << options_.edge_blur_px
    << " px, clamp " << options_.max_depth << " m, seed " << options_.seed << ")";
  return s.str();
}

cv::Mat SimulatedDepthPredictor::degrade(const cv::Mat& ground_truth, int frame_index) const {
  const auto& o = options_;
  cv::Mat depth(ground_truth.size(), CV_32FC1);
  for (int y = 0; y < depth.rows; ++y)
    for (int x = 0; x < depth.cols; ++x) {
      const float d = ground_truth.at<float>(y, x);
      depth.at<float>(y, x) = std::isfinite(d) && d > 0 ? std::min(d, float(o.max_depth))
                                                        : float(o.max_depth);
    }
  if (o.edge_blur_px > 0) cv::GaussianBlur(depth, depth, cv::Size(0, 0), o.edge_blur_px);

  const cv::Mat field =
      lowFrequencyField(depth.cols, depth.rows, o.lowfreq_cell_px, o.lowfreq_sigma,
                        generatorFor(o.seed, frame_index, 1));
  std::mt19937 noise_rng = generatorFor(o.seed, frame_index, 2);
  std::normal_distribution<double> noise(0.0, o.noise_sigma > 0 ? o.noise_sigma : 1.0);
  for (int y = 0; y < depth.rows; ++y)
    for (int x = 0; x < depth.cols; ++x) {
      const double n = o.noise_sigma > 0 ? noise(noise_rng) : 0.0;
      const double d = depth.at<float>(y, x) * o.scale * std::exp(field.at<float>(y, x) + n);
      depth.at<float>(y, x) = float(std::clamp(d, o.min_depth, o.max_depth));
    }
  return depth;
}

cv::Mat SimulatedDepthPredictor::predict(const cv::Mat&, const geometry::PinholeCamera& camera,
                                         const FrameContext& frame) {
  return degrade(detail::requireDepth(frame.ground_truth_depth, camera, frame,
                                      "ground-truth depth", "SEQ/depth_gt (simulated depth "
                                                            "needs a synthetic drive)"),
                 frame.frame_index);
}

}  // namespace cnnsvo::depth
