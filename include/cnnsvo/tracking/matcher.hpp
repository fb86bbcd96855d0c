#pragma once
// Direct matching of a map point in a new frame (rpg_svo Matcher::findMatchDirect, reference
// section 2.7): take the keyframe observation with the closest viewing direction, warp its
// patch into the new view (affine warp at the point's depth), pick the pyramid level where the
// warped patch has its reference size, and refine the projected position with align2D (the
// features are corners; SVO aligns edgelets with align1D).
#include "cnnsvo/map/frame.hpp"
#include "cnnsvo/tracking/feature_alignment.hpp"

namespace cnnsvo::tracking {

struct MatchResult {
  geometry::Vec2 px;  // level-0 pixel in the current frame
  int level = 0;      // search level the alignment ran on
};

// A reference patch searched this many levels below its feature's level (magnified 4x) or more
// is not aligned: the search level follows the scale change alone, so a corner found on level 2
// or 3 and seen at about its scale is refused.
constexpr int kRefusedMagnificationLevels = 2;

struct MatcherOptions {
  int max_search_level = 3;  // n_pyr_levels - 1
  AlignmentOptions alignment;
};

// `px_predicted`: the point projected with the current pose estimate (level-0 pixel). Empty
// when the point has no usable observation, its patch leaves the reference or the current
// image, the search level lies two or more levels below the reference feature's (its patch
// would be magnified 4x or more), or the alignment does not converge.
std::optional<MatchResult> findMatchDirect(const map::MapPoint& point, const map::Frame& cur,
                                           const geometry::Vec2& px_predicted,
                                           const MatcherOptions& options = {});

}  // namespace cnnsvo::tracking
