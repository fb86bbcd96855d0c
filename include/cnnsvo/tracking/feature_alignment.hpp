#pragma once
// Feature alignment (SVO section IV.B; rpg_svo feature_alignment.cpp): refines the position of
// a feature in the current image by aligning a reference patch, already warped into the
// current view, with inverse-compositional Gauss-Newton on position and a mean intensity
// offset. align2D moves freely (corners), align1D only along a direction (edgelets).
#include <opencv2/core.hpp>

#include "cnnsvo/geometry/so3.hpp"

namespace cnnsvo::tracking {

constexpr int kAlignPatchHalf = 4;                      // 8x8 patches, as SVO
constexpr int kAlignPatchSize = 2 * kAlignPatchHalf;
constexpr int kAlignBorderedSize = kAlignPatchSize + 2; // one pixel more for gradients

// A reference patch as it appears in the current image: 10x10 samples centred on the feature
// (row-major, float), the inner 8x8 being the patch.
struct WarpedPatch {
  float bordered[kAlignBorderedSize * kAlignBorderedSize];
  float at(int x, int y) const { return bordered[(y + 1) * kAlignBorderedSize + (x + 1)]; }
};

struct AlignmentOptions {
  int max_iterations = 10;      // subpix_n_iter
  double min_update_px = 0.03;  // converged when the position update is smaller than this
  bool halve_reversing_steps = false;  // halve a step that reverses the last (rpg_svo: no; see .cpp)
};

// Refines `px` (pixel on this level of the current image, in/out) so that the patch around it
// matches `patch`. False when the patch leaves the image or it does not converge.
bool align2D(const cv::Mat& image, const WarpedPatch& patch, geometry::Vec2& px,
             const AlignmentOptions& options = {});

// Same along the unit `direction` only (SVO's edgelets, along their gradient; a gradient maps
// into the current view by A^-T, not by the warp A itself). The detector finds corners only,
// so the matcher does not call it.
bool align1D(const cv::Mat& image, const WarpedPatch& patch, const geometry::Vec2& direction,
             geometry::Vec2& px, const AlignmentOptions& options = {});

}  // namespace cnnsvo::tracking
