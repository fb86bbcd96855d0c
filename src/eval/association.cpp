#include "cnnsvo/eval/association.hpp"

#include <algorithm>
#include <cmath>
#include <unordered_map>

#include "cnnsvo/error.hpp"

namespace cnnsvo::eval {

namespace {
// Index of the stamp nearest to t; the first of equals, like numpy's argmin. `sorted` stamps
// allow a binary search; otherwise a scan.
size_t nearestStamp(const std::vector<double>& stamps, double t, bool sorted) {
  if (!sorted) {
    size_t best = 0;
    for (size_t i = 1; i < stamps.size(); ++i)
      if (std::abs(stamps[i] - t) < std::abs(stamps[best] - t)) best = i;
    return best;
  }
  const auto it = std::lower_bound(stamps.begin(), stamps.end(), t);
  size_t hi = static_cast<size_t>(it - stamps.begin());
  if (hi == stamps.size()) return stamps.size() - 1;
  if (hi == 0) return 0;
  // Among equal stamps lower_bound gives the first; prefer the earlier neighbour on a tie.
  size_t lo = hi - 1;
  while (lo > 0 && stamps[lo - 1] == stamps[lo]) --lo;
  return std::abs(stamps[lo] - t) <= std::abs(stamps[hi] - t) ? lo : hi;
}
}  // namespace

Association associateByTime(const io::Trajectory& est, const io::Trajectory& ref,
                            double max_diff) {
  // evo: the estimate is "long" only when it has strictly more poses than the reference.
  const bool est_longer = est.times.size() > ref.times.size();
  const auto& short_times = est_longer ? ref.times : est.times;
  const auto& long_times = est_longer ? est.times : ref.times;
  const bool sorted = std::is_sorted(long_times.begin(), long_times.end());

  Association a;
  a.method = "timestamp";
  for (size_t s = 0; s < short_times.size(); ++s) {
    const size_t l = nearestStamp(long_times, short_times[s], sorted);
    if (std::abs(long_times[l] - short_times[s]) > max_diff) continue;
    a.est.push_back(est_longer ? l : s);
    a.ref.push_back(est_longer ? s : l);
  }
  if (a.size() == 0)
    throw InputError(est.source + " vs " + ref.source, "timestamps",
                     "at least one estimate stamp within " + std::to_string(max_diff) +
                         " s of a reference stamp (no overlap; check the time bases or "
                         "--max-diff)");
  return a;
}

Association associateByIndex(const io::Trajectory& est, const io::Trajectory& ref) {
  std::unordered_map<long, size_t> ref_by_frame;
  for (size_t i = 0; i < ref.frame_indices.size(); ++i) ref_by_frame.emplace(ref.frame_indices[i], i);
  Association a;
  a.method = "frame index";
  for (size_t k = 0; k < est.frame_indices.size(); ++k) {
    const auto it = ref_by_frame.find(est.frame_indices[k]);
    if (it == ref_by_frame.end()) continue;
    a.est.push_back(k);
    a.ref.push_back(it->second);
  }
  if (a.size() == 0)
    throw InputError(est.source + " vs " + ref.source, "frame indices",
                     "at least one estimate frame index present in the reference");
  return a;
}

Association associate(const io::Trajectory& est, const io::Trajectory& ref, double max_diff) {
  if (est.hasTimes() && ref.hasTimes()) return associateByTime(est, ref, max_diff);
  if (est.hasFrameIndices() && ref.hasFrameIndices()) return associateByIndex(est, ref);
  const bool est_lacks = !est.hasTimes();
  throw InputError(est_lacks ? est.source : ref.source, "timestamps",
                   std::string("timestamps to associate with the ") +
                       (est_lacks ? "reference" : "estimate") + " (pass " +
                       (est_lacks ? "--est-times" : "--ref-times") + " FILE)");
}

}  // namespace cnnsvo::eval
