#pragma once
// Pairs estimate poses with reference poses, by timestamp (evo's rule) or by frame index.
#include <string>
#include <vector>

#include "cnnsvo/io/trajectory_io.hpp"

namespace cnnsvo::eval {

struct Association {
  std::vector<size_t> est;  // est[k] pairs with ref[k]
  std::vector<size_t> ref;
  std::string method;       // "timestamp" or "frame index"
  size_t size() const { return est.size(); }
};

// evo's sync.associate_trajectories: for each pose of the shorter trajectory (the estimate on
// a tie) the nearest stamp of the longer one (the first of equals), accepted within max_diff
// seconds (inclusive). As in evo, two poses of the shorter trajectory may pair with the same
// pose of the longer one (where the longer has a gap): the result does not depend on the order
// the poses are visited in, and its numbers are evo's. Pairs follow the shorter trajectory's
// order. Throws InputError when nothing matches.
Association associateByTime(const io::Trajectory& est, const io::Trajectory& ref, double max_diff);

// Equal frame numbers pair up (kitti-index estimates against a KITTI reference).
Association associateByIndex(const io::Trajectory& est, const io::Trajectory& ref);

// By timestamp when both sides have times, else by frame index when both have indices;
// throws InputError naming the side that lacks timestamps otherwise.
Association associate(const io::Trajectory& est, const io::Trajectory& ref, double max_diff);

}  // namespace cnnsvo::eval
