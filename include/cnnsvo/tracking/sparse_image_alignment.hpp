#pragma once
// Sparse image alignment (SVO, Forster et al. 2014, section IV.A; rpg_svo sparse_img_align.cpp):
// the relative pose between the reference frame and the current frame that minimises the
// photometric error of small patches around the reference features with known 3-D points.
// Inverse compositional Gauss-Newton: the Jacobians are computed once on the reference image,
// the update is applied inversely, T_cur_ref <- T_cur_ref * exp(-delta); coarse to fine over
// pyramid levels; an iteration that raises the cost is rolled back and ends the level.
#include "cnnsvo/map/frame.hpp"

namespace cnnsvo::tracking {

struct SparseAlignmentOptions {
  int max_level = 4;       // klt_max_level: coarsest level
  int min_level = 2;       // klt_min_level: finest level
  int max_iterations = 10; // sparse_img_align_iter (CNN-SVO; SVO 1.0: 30)
  double eps = 1e-6;       // stop when the largest update component is below this (SVO: 1e-6)
  // Tukey weights on the residuals, scale from their median absolute deviation (per level):
  // patches across occlusion boundaries or specular spots stop pulling the pose.
  bool robust_weights = true;
  // Not in SVO: each patch pixel back-projected onto the fronto-parallel plane through the
  // feature's point (as DSO's pattern pixels share their point's inverse depth) and projected
  // on its own, so a patch scales and shears with the motion instead of keeping its reference
  // shape. A 1 m step towards points 10 m away scales them by 10 %; the unwarped model's optimum
  // then lies mm away from the true pose. Costs about twice the alignment time.
  bool plane_patches = false;
};

struct SparseAlignmentResult {
  geometry::SE3 T_cur_ref;
  // Reference features with a point whose patch lies inside the current image at the finest
  // level at the returned pose (SVO's measurements / patch area): what the relocalisation and
  // quality tests count.
  int features_used = 0;
  int iterations = 0;           // summed over levels
  // Grey levels, unweighted, over those patches at the returned pose: the photometric error two
  // alignments of the same frames can be compared by (the Tukey loss has each one's own scale).
  double final_rms = 0;
  bool converged = false;       // the finest level ended on a small update or a rollback
};

class SparseImageAligner {
 public:
  explicit SparseImageAligner(SparseAlignmentOptions options = {}) : options_(options) {}
  // Refines T_cur_ref (initial guess, e.g. the previous pose or the motion model) for `cur`
  // against the features of `ref` that have a point. Both frames need pyramids reaching
  // max_level.
  SparseAlignmentResult align(const map::Frame& ref, const map::Frame& cur,
                              const geometry::SE3& T_cur_ref_initial) const;

 private:
  SparseAlignmentOptions options_;
};

}  // namespace cnnsvo::tracking
