#pragma once
// Order statistics for the figures the programs and tests report: one definition, so that a
// "median" means the same in every table.
#include <algorithm>
#include <cmath>
#include <vector>

namespace cnnsvo {

// The median; for an even count the mean of the two middle values; 0 for none.
inline double median(std::vector<double> v) {
  if (v.empty()) return 0;
  const size_t n = v.size();
  std::nth_element(v.begin(), v.begin() + long(n / 2), v.end());
  const double upper = v[n / 2];
  if (n % 2) return upper;
  return 0.5 * (*std::max_element(v.begin(), v.begin() + long(n / 2)) + upper);
}

// The p-th percentile by the nearest-rank method (p in (0, 100]); 0 for none.
inline double percentile(std::vector<double> v, double p) {
  if (v.empty()) return 0;
  std::sort(v.begin(), v.end());
  const auto rank = static_cast<size_t>(std::ceil(p / 100.0 * double(v.size())));
  return v[std::clamp<size_t>(rank, 1, v.size()) - 1];
}

}  // namespace cnnsvo
