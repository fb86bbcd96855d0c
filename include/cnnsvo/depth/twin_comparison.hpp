#pragma once
// A network output of the Vulkan executor against its CPU twin's (kernels/): the measure every
// network test and `cnnsvo-bench-depth --verify` hold the device to. Floats summed in another
// order differ by rounding only, so the relative L2 error is small; a shader that skips an
// element leaves the NaN it was poisoned with, which is counted, not averaged away.
#include <cstddef>
#include <vector>

namespace cnnsvo::depth {

struct TwinComparison {
  // Tolerance of the network tests on lavapipe (float32 sums in another order).
  static constexpr double kTolerance = 1e-4;

  std::size_t elements = 0;    // compared values (0 when the sizes differ)
  std::size_t non_finite = 0;  // device values that are NaN or infinite
  bool size_mismatch = false;
  double rel_l2 = 0;   // ||device - twin|| / ||twin|| over the finite device values
  double max_abs = 0;  // largest |device - twin| over them

  bool passed(double tolerance = kTolerance) const {
    return !size_mismatch && non_finite == 0 && rel_l2 <= tolerance;
  }
};

TwinComparison compareWithTwin(const std::vector<float>& device, const std::vector<float>& twin);

}  // namespace cnnsvo::depth
