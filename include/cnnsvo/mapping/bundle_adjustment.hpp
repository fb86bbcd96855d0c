#pragma once
// Bundle adjustment with Ceres (reference sections 1.10 and 2.13; SVO's g2o localBA and
// twoViewBA): keyframe poses and their points refined on unit-plane reprojection errors
// (measured in pixels, i.e. times the focal length) with a Huber loss; keyframes outside the
// core that observe the points enter as fixed; afterwards observations whose error exceeds
// the threshold are removed (the feature drops its point; a point left with fewer than two
// observations is deleted). The problem is built from a copy of what it reads of the map and
// written back at the end, so a map shared with the tracker is locked only for those two steps
// (LocalBundleAdjustment), not while Ceres solves.
#include <memory>
#include <vector>

#include "cnnsvo/map/map.hpp"

namespace cnnsvo::mapping {

struct BundleAdjustmentOptions {
  int max_iterations = 10;      // loba_num_iter
  double huber_px = 2.0;        // loba_thresh * loba_robust_huber_width
  double outlier_px = 2.0;      // loba_thresh
  int threads = 1;
  // The residual's Jacobians by Ceres' automatic differentiation instead of the analytic ones
  // (reprojection_cost.hpp): the same optimum, for comparing their cost in the benchmark.
  bool automatic_differentiation = false;
};

struct BundleAdjustmentResult {
  int optimized_keyframes = 0, fixed_keyframes = 0, points = 0, fixed_points = 0;
  int residuals = 0, outliers_removed = 0, iterations = 0;
  double initial_rms_px = 0, final_rms_px = 0;  // over all residuals, before/after
  double solve_ms = 0;  // the three steps, not the waits for the map between them
  // Where Ceres spent its time (Solver::Summary): building the problem's program, Jacobian
  // and residual evaluations, and the Schur-complement solves.
  double preprocessor_ms = 0, jacobian_ms = 0, residual_ms = 0, linear_solver_ms = 0;
};

// Refines `core` keyframes and every point they observe; other keyframes observing those
// points are held fixed (with none, the oldest two core keyframes; the oldest alone in a
// two-keyframe map), and so are the keyframes that hold a depth-prior recovery's gauge
// (map::Frame::holdsGauge). A point seen by a single keyframe of the problem has no depth
// constraint and is held fixed. An observation of a point behind its keyframe's camera, before
// or after, is removed as an outlier (no step may take a point behind a camera). SVO's twoViewBA
// after the first map is this on the second keyframe: with two keyframes the older is held.
BundleAdjustmentResult localBundleAdjustment(const std::vector<std::shared_ptr<map::Frame>>& core,
                                             const map::Map& map,
                                             const BundleAdjustmentOptions& options = {});

// The same in three steps, for a map the tracker goes on using meanwhile: the constructor reads
// the map (hold its lock), solve() touches nothing of it (release the lock), writeBack() writes
// the poses, the points and the outlier removal (hold it again) and returns the result. What
// the tracker changed meanwhile is respected: a keyframe that left the map is not written, a
// point it deleted is not moved, a point it moved gets BA's step added to its new position, an
// observation whose feature it dropped is not removed again.
class LocalBundleAdjustment {
 public:
  LocalBundleAdjustment(const std::vector<std::shared_ptr<map::Frame>>& core, const map::Map& map,
                        const BundleAdjustmentOptions& options = {});
  ~LocalBundleAdjustment();
  LocalBundleAdjustment(const LocalBundleAdjustment&) = delete;
  LocalBundleAdjustment& operator=(const LocalBundleAdjustment&) = delete;
  void solve();
  BundleAdjustmentResult writeBack(const map::Map& map);

 private:
  struct State;
  std::unique_ptr<State> state_;
};

// The core keyframes for a new keyframe, n in all: itself and the n - 1 of its `candidates`
// nearest overlapping keyframes that project the most points into it, each point credited to
// the nearest keyframe observing it, the nearer first among equals: SVO's setCoreKfs over its
// reprojector's overlap list, keeping the first n as the online frame handler does (reference
// sections 1.7, 1.10 and 2.7).
std::vector<std::shared_ptr<map::Frame>> coreKeyframes(const std::shared_ptr<map::Frame>& keyframe,
                                                       const map::Map& map, int n, int candidates = 20);

}  // namespace cnnsvo::mapping
