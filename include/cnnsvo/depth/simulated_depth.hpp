#pragma once
// A simulated depth network: ground-truth depth degraded the way a monocular CNN errs, so the
// system can be tested without trained weights. Per frame:
//   1. sky / missing depth becomes max_depth (a CNN predicts "far", never "none");
//   2. blur across depth edges: Gaussian of edge_blur_px on depth (foreground bleeds into the
//      background and back, as CNN depth is smooth across object boundaries);
//   3. d *= scale * exp(f(x, y)) * exp(n(x, y)), with f a smooth low-frequency field (random
//      values on a grid of lowfreq_cell_px cells, bicubic upsampled, normalised to zero mean and
//      standard deviation lowfreq_sigma) and n per-pixel Gaussian noise of noise_sigma;
//   4. clamp to [min_depth, max_depth].
// With the defaults the mean absolute relative error is about 10 % (measured in the tests).
// Deterministic: the same seed and frame index give the same map.
#include <cstdint>

#include "cnnsvo/depth/depth_predictor.hpp"

namespace cnnsvo::depth {

struct SimulatedDepthOptions {
  double scale = 1.08;           // global scale error (monocular CNNs are off in scale)
  double lowfreq_sigma = 0.07;   // std of the smooth log-depth error
  int lowfreq_cell_px = 48;      // size of the cells of that field
  double noise_sigma = 0.03;     // std of the per-pixel log-depth noise
  double edge_blur_px = 1.5;     // Gaussian sigma of the blur across depth edges (0 = off)
  double min_depth = 1e-3, max_depth = 80.0;  // metres; monodepth-style clamp
  std::uint32_t seed = 1;
};

class SimulatedDepthPredictor : public DepthPredictor {
 public:
  explicit SimulatedDepthPredictor(SimulatedDepthOptions options = {});
  std::string describe() const override;
  bool fromGroundTruth() const override { return true; }
  cv::Mat predict(const cv::Mat& image, const geometry::PinholeCamera& camera,
                  const FrameContext& frame) override;

  // The degradation alone, for tests and tools: ground truth (CV_32FC1) -> simulated.
  cv::Mat degrade(const cv::Mat& ground_truth, int frame_index) const;
  const SimulatedDepthOptions& options() const { return options_; }

 private:
  SimulatedDepthOptions options_;
};

}  // namespace cnnsvo::depth
