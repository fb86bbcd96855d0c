#pragma once
// Absolute position error along the path, as a PNG: what the top view cannot show at its scale
// (a 5 cm error on a 300 m drive is under a pixel there). One curve per estimate against the
// distance travelled along the reference, each with its median as a dashed line.
#include <string>
#include <vector>

#include "cnnsvo/eval/association.hpp"
#include "cnnsvo/eval/metrics.hpp"

namespace cnnsvo::eval {

struct ErrorCurve {
  std::string label;
  std::vector<double> distance_m;  // along the reference path, non-decreasing
  std::vector<double> error_m;     // position error at that distance (same length)
  int b = 0, g = 0, r = 0;         // line colour (OpenCV BGR)
  // Indices i (ascending) where the line does not join point i - 1 to point i: a gap in the data.
  std::vector<size_t> breaks = {};
};

// Where consecutive pairs of an association skip three or more poses of the sparser trajectory
// (the one whose index advances by 1 from pair to pair, or either where both do): those poses
// found no partner, so the other trajectory has no data there (a motion-capture gap, lost
// tracking). A sparse estimate against a dense reference (keyframes) has no break however
// unevenly it is spaced.
std::vector<size_t> associationGaps(const Association& association);

// Distance travelled along `poses` (camera centres) at each pose, starting at 0.
std::vector<double> distanceAlongPath(const std::vector<geometry::SE3>& poses);

// The curve of an aligned pair: distance along its reference poses, absoluteErrors().
ErrorCurve errorCurve(const AlignedPair& pair, const std::string& label, int b, int g, int r);

// Error [m] against distance [m], ticks on both axes, a legend with each curve's median. Throws
// InputError naming `path` for no curve, an empty curve, lengths that differ, a non-finite
// value, or a file that cannot be written.
void plotErrorAlongPath(const std::string& path, const std::vector<ErrorCurve>& curves,
                        const std::string& title);

}  // namespace cnnsvo::eval
