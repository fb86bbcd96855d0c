#pragma once
// Epipolar search (rpg_svo Matcher::findEpipolarMatchDirect, reference section 2.11): the
// seed's patch, warped into the current view at the estimated depth, is compared along the
// segment of the epipolar line between the depths of the prior interval by ZMSSD on 8x8 pixel
// patches in steps of 0.7 px at the search level; the best position (if good enough) is refined
// by align2D and the depth triangulated from the two rays.
#include <optional>

#include "cnnsvo/map/frame.hpp"
#include "cnnsvo/tracking/feature_alignment.hpp"

namespace cnnsvo::mapping {

struct EpipolarMatcherOptions {
  int max_search_level = 3;          // n_pyr_levels - 1
  double max_epi_length_optim = 2.0; // shorter segments: align2D from the midpoint directly
  int max_epi_search_steps = 1000;
  double step_px = 0.7;
  int max_zmssd = 2000 * 64;         // acceptance threshold of the best score
  // Sub-pixel refinement. More iterations than SVO's 10: the patch is warped from an earlier,
  // smaller view, so it is smoother than the current image and the inverse-compositional step
  // overshoots; the oscillation decays but needs more than 10 steps for about half the seeds
  // of a 1 m forward step, and on some it never decays (a two-cycle about the true match), so
  // a step reversing the previous one is halved: 5 more true matches of 580, none more wrong
  // (test_mapping, docs/BENCHMARKS.md seventh session).
  tracking::AlignmentOptions alignment{30, 0.03, true};
};

struct EpipolarMatch {
  double depth = 0;                  // along the reference bearing [m]
  geometry::Vec2 px_cur;             // level-0 pixel in the current frame
  int search_level = 0;
  int steps = 0;                     // positions scored (0 when aligned directly)
  double epi_length_px = 0;          // search-level pixels, of the part searched
};

// Why a search gave no match. The depth filter counts only a search that found nothing like
// the patch as an outlier; where the geometry allowed no search (or no depth from the match),
// the frame says nothing about the seed.
enum class EpipolarFailure {
  None,         // matched
  NoMatch,      // searched: the best score is above the threshold, or the refinement failed
  NotSearched,  // the estimate or the whole segment behind the camera, off the image or in
                // its border band (no patch fits), the segment longer than the step cap, the
                // patch leaving the reference image, or rays too nearly parallel to triangulate
};

struct EpipolarSearch {
  std::optional<EpipolarMatch> match;
  EpipolarFailure failure = EpipolarFailure::NotSearched;
};

// The reference feature (px, bearing, level) of `ref`, the depth estimate and the interval
// [d_min, d_max] to search. Only the part of the segment in front of the current camera and
// inside its image is searched.
EpipolarSearch findEpipolarMatchDirect(const map::Frame& ref, const map::Frame& cur,
                                       const geometry::Vec2& px_ref,
                                       const geometry::Vec3& bearing_ref, int level_ref,
                                       double depth_estimate, double depth_min, double depth_max,
                                       const EpipolarMatcherOptions& options = {});

// Zero-mean SSD of two 8x8 patches (rpg_vikit ZMSSD): sum (A - B)^2 - (sum A - sum B)^2 / 64.
int zmssd8x8(const unsigned char* a, int a_stride, const unsigned char* b, int b_stride);

// Depth along f_ref of the point seen along f_ref from the reference and f_cur from the current
// camera (two-ray least squares, rpg_svo depthFromTriangulation, its distance where the rays
// meet behind: see the source); empty when the rays are (nearly) parallel.
std::optional<double> depthFromTriangulation(const geometry::SE3& T_cur_ref,
                                             const geometry::Vec3& f_ref,
                                             const geometry::Vec3& f_cur);

}  // namespace cnnsvo::mapping
