#pragma once
// The paper's depth-filter comparison (its Fig. 4: seeds after 0, 3 and 5 updates) in numbers:
// along a drive with true poses and ground-truth depth, every reference keyframe gets seeds
// from the CNN prior and, separately, from SVO's prior; the following frames update them with
// the true poses (tracking is assumed, as in the paper's section III), optionally after the
// keyframes before it, as the mapper re-feeds them (refeed_keyframes). Per prior:
//  - how many updates a seed needs to pass the convergence test, and how many converge to a
//    wrong depth (relative error over 5 %), from a filter as the mapper runs it;
//  - the mean absolute relative depth error and relative sigma after k updates, from the same
//    seeds with the convergence test switched off (so every seed keeps being updated).
// Seeds count where the ground truth has one depth across what the matcher compares (the 8x8
// patch and its border at the seed's level, within 2 %): a seed whose patch straddles a depth
// edge has no single true depth.
#include <functional>
#include <optional>
#include <vector>

#include <opencv2/core.hpp>

#include "cnnsvo/geometry/pinhole_camera.hpp"
#include "cnnsvo/geometry/se3.hpp"
#include "cnnsvo/mapping/depth_filter.hpp"

namespace cnnsvo::mapping {

struct ConvergenceFrame {
  cv::Mat image;        // CV_8UC1 at the camera size
  cv::Mat depth_gt;     // CV_32FC1 z-depth, non-finite where unknown
  cv::Mat depth_prior;  // CV_32FC1 z-depth of the network (read on reference keyframes only)
  geometry::SE3 T_world_cam;
};

struct ConvergenceOptions {
  // Its prior is ignored: both priors are run. The CNN prior runs as the mapper would; the SVO
  // prior is held to the CNN seeds' convergence test, so that the two priors' update counts
  // compare (the paper's comparison: how soon each prior's seeds reach the same certainty).
  // Where the filter holds the SVO prior's seeds to another test (seed_convergence_relative:
  // cnn), the SVO prior is also run under that one, as the mapper runs it
  // (ConvergenceReport::svo_own_test).
  DepthFilterOptions filter;
  int reference_every = 10;    // a reference keyframe every this many frames
  int updates = 5;             // frames fed after each reference keyframe
  // Keyframes before the reference re-fed to its new seeds first, oldest first, as the mapper
  // does (core_n_kfs_df; 0 = the paper's Fig. 4, following frames only). They are the frames
  // just before the reference: with CNN-SVO's parameters every frame of the rendered drive is a
  // keyframe (kfselect_mindist 0.01 against 1 m steps at 10-20 m).
  int refeed_keyframes = 0;
  double wrong_error = 0.05;   // a converged seed farther than this from the truth is wrong
  double accurate_error = 0.02;  // and one this close is accurate (issue 6's acceptance: 95 %)
  // Upper edges of the true-depth bins of the converged seeds' breakdown [m]; the last bin
  // takes everything beyond.
  std::vector<double> depth_bin_edges_m = {10, 20, 30, 50};
};

struct ConvergenceCurvePoint {
  int updates = 0;             // measurements fused (0 = the prior)
  int seeds = 0;               // seeds that reached this many
  double mean_abs_error = 0;   // |d - d_true| / d_true, mean over those seeds
  double mean_sigma = 0;       // sigma / mu of the inverse depth (relative depth deviation)
};

// Converged seeds whose true depth lies in [min_m, max_m). Under the absolute test (sigma <
// z_range / threshold, the same bound in inverse depth for near and far seeds) sigma/mu at
// convergence, and the error, grow with the depth; under the relative one they do not.
struct DepthBinConvergence {
  double min_m = 0, max_m = 0;  // max_m is +inf for the last bin
  int converged = 0;
  double wrong_fraction = 0;    // of those, error > wrong_error
  double median_error = 0;      // |d - d_true| / d_true
  double median_sigma = 0;      // sigma / mu at convergence
};

struct PriorConvergence {
  int seeds = 0;                       // seeds with a single true depth
  int converged = 0;                   // of those, converged within `updates` frames
  // [k - 1]: converged after k updates, k = 1 .. refeed_keyframes + updates (a seed measures the
  // re-fed keyframes and the following frames)
  std::vector<int> updates_histogram;
  double median_updates = 0;           // over the converged seeds
  double wrong_fraction = 0;           // converged seeds with error > wrong_error
  double accurate_fraction = 0;        // converged seeds with error <= accurate_error
  double median_converged_error = 0;
  std::vector<ConvergenceCurvePoint> curve;  // k = 0 .. refeed_keyframes + updates
  std::vector<DepthBinConvergence> by_depth; // converged seeds by true depth
};

struct ConvergenceReport {
  int reference_keyframes = 0;
  // References left out: no corner with a ground-truth depth (a blank or over-exposed frame
  // seeds nothing, so there is nothing to measure).
  int skipped_references = 0;
  PriorConvergence cnn, svo;
  // The SVO prior under the mapper's own test for its seeds, where that is not the common one
  // (its error and sigma curves are the same seeds' as `svo`'s: the curves run untested).
  std::optional<PriorConvergence> svo_own_test;
};

// The filter options the experiment holds the SVO prior's seeds to: the CNN seeds' test (what
// the report's `svo` is measured with).
DepthFilterOptions commonTestOptions(const ConvergenceOptions& options);

// The reference keyframes of a drive of `frame_count` frames: r = refeed_keyframes, then every
// reference_every frames while r + updates < frame_count.
std::vector<int> referenceKeyframes(int frame_count, const ConvergenceOptions& options);

// `read(i)` gives frame i of `frame_count`; `progress(done, total)` is called after each
// reference keyframe. Throws InputError for frames whose image or depth does not fit `camera`.
ConvergenceReport runConvergenceExperiment(const geometry::PinholeCamera& camera, int frame_count,
                                           const std::function<ConvergenceFrame(int)>& read,
                                           const ConvergenceOptions& options,
                                           const std::function<void(int, int)>& progress = {});

// The true depth along the bearing at a keyframe pixel whose ground-truth z-depth varies by
// under 2 % over the square the epipolar matcher's 10x10 bordered patch covers at `level`
// (10 * 2^level pixels wide, 11x11 at level 0); empty otherwise (or where the square leaves
// the image). A level-3 corner's patch spans 80 px; a 7x7 check at its centre took the
// background's depth for seeds matched on a foreground silhouette.
std::optional<double> singleTrueDepth(const cv::Mat& depth_gt, const geometry::PinholeCamera& camera,
                                      const geometry::Vec2& px, int level);

}  // namespace cnnsvo::mapping
