#pragma once
// The depth network as the predictor adaptor (network_depth_predictor.hpp) sees it: one
// prepared input in, disparity out. Implemented by the Vulkan executor (vulkan_network.hpp)
// and the CPU twin (cpu_network.hpp). Standard library only, so the executors stay in the
// network core, free of OpenCV.
#include <string>
#include <vector>

#include "kernels/input_prep.hpp"
#include "kernels/tensor.hpp"

namespace cnnsvo::depth {

// Runs the network on one prepared input. Implemented by the Vulkan executor and the CPU twin.
class DisparityNetwork {
 public:
  virtual ~DisparityNetwork() = default;
  virtual std::string describe() const = 0;
  virtual int inputWidth() const = 0;
  virtual int inputHeight() const = 0;
  // rgb: 3 x H x W planar (NCHW), values in [0, 1]. Returns disp1 channel 0, H x W row-major.
  virtual std::vector<float> disparity(const std::vector<float>& rgb) = 0;
  // The camera-image path: input preparation (kernels/input_prep.hpp: 8-bit grey/RGB/BGR of
  // any size -> RGB [0, 1] at the network size) then the network. This default runs the C++
  // twin on the host; the Vulkan executor overrides it to run the shader in front of the
  // network in its one command buffer.
  virtual std::vector<float> disparityFromImage(const kernels::ImageU8View& image,
                                                kernels::ResizeFilter filter) {
    return disparity(kernels::prepareInput(image, inputWidth(), inputHeight(), filter).data);
  }
};

}  // namespace cnnsvo::depth
