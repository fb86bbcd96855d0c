#include "cnnsvo/eval/kitti_segments.hpp"

#include <algorithm>
#include <cmath>

namespace cnnsvo::eval {

using geometry::Mat4;
using geometry::SE3;

KittiSegmentResult kittiSegmentErrors(const AlignedPair& pair, const io::Trajectory& ref) {
  static const double kLengths[] = {100, 200, 300, 400, 500, 600, 700, 800};
  constexpr size_t kStepSize = 10;  // the devkit's start-frame step

  std::vector<double> dist(ref.size(), 0.0);  // path length along the full reference
  for (size_t i = 1; i < ref.size(); ++i)
    dist[i] = dist[i - 1] + (ref.poses[i].translation() - ref.poses[i - 1].translation()).norm();

  std::vector<long> est_of_ref(ref.size(), -1);  // aligned estimate for each reference pose
  for (size_t k = 0; k < pair.association.size(); ++k)
    est_of_ref[pair.association.ref[k]] = static_cast<long>(k);

  KittiSegmentResult result;
  struct Segment { double t_err, r_err; size_t length_index; };
  std::vector<Segment> segments;
  for (size_t first = 0; first < ref.size(); first += kStepSize) {
    for (size_t li = 0; li < std::size(kLengths); ++li) {
      const auto end = std::upper_bound(dist.begin() + long(first), dist.end(),
                                        dist[first] + kLengths[li]);
      if (end == dist.end()) continue;
      const size_t last = static_cast<size_t>(end - dist.begin());
      ++result.possible;
      if (est_of_ref[first] < 0 || est_of_ref[last] < 0) continue;
      // The devkit's general 4x4 inverses: with 7-digit rotation matrices, R^T instead would
      // move the rotation errors by 1e-3 (acos is ill-conditioned near zero).
      const Mat4 delta_ref = ref.poses[first].matrix().inverse() * ref.poses[last].matrix();
      const Mat4 delta_est = pair.est[size_t(est_of_ref[first])].matrix().inverse() *
                             pair.est[size_t(est_of_ref[last])].matrix();
      const Mat4 E = delta_est.inverse() * delta_ref;
      segments.push_back({E.topRightCorner<3, 1>().norm() / kLengths[li],
                          rotationAngle(E.topLeftCorner<3, 3>()) / kLengths[li], li});
    }
  }

  result.count = segments.size();
  const double to_deg_per_100m = 180.0 / M_PI * 100.0;
  if (!segments.empty()) {
    double t = 0, r = 0;
    for (const auto& s : segments) {
      t += s.t_err;
      r += s.r_err;
    }
    result.translation_percent = t * 100.0 / double(segments.size());
    result.rotation_deg_per_100m = r * to_deg_per_100m / double(segments.size());
  }
  for (size_t li = 0; li < std::size(kLengths); ++li) {
    SegmentLengthError e;
    e.length = kLengths[li];
    for (const auto& s : segments) {
      if (s.length_index != li) continue;
      ++e.count;
      e.translation_percent += s.t_err;
      e.rotation_deg_per_100m += s.r_err;
    }
    if (e.count == 0) continue;
    e.translation_percent *= 100.0 / double(e.count);
    e.rotation_deg_per_100m *= to_deg_per_100m / double(e.count);
    result.per_length.push_back(e);
  }
  return result;
}

}  // namespace cnnsvo::eval
