#include "cnnsvo/depth/twin_comparison.hpp"

#include <algorithm>
#include <cmath>
#include <limits>

namespace cnnsvo::depth {

TwinComparison compareWithTwin(const std::vector<float>& device, const std::vector<float>& twin) {
  TwinComparison c;
  if (device.size() != twin.size()) {
    c.size_mismatch = true;
    c.rel_l2 = std::numeric_limits<double>::infinity();
    return c;
  }
  c.elements = device.size();
  double num = 0, den = 0;
  for (std::size_t i = 0; i < device.size(); ++i) {
    if (!std::isfinite(device[i])) {
      ++c.non_finite;
      continue;
    }
    const double d = double(device[i]) - double(twin[i]);
    num += d * d;
    den += double(twin[i]) * double(twin[i]);
    c.max_abs = std::max(c.max_abs, std::abs(d));
  }
  // An all-zero twin: only an all-zero device output agrees with it.
  c.rel_l2 = den > 0 ? std::sqrt(num / den) : (num > 0 ? std::numeric_limits<double>::infinity() : 0.0);
  return c;
}

}  // namespace cnnsvo::depth
