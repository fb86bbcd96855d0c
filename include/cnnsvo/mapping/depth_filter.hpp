#pragma once
// The depth filter (SVO section IV.D, CNN-SVO's seeds; rpg_svo depth_filter.cpp, reference
// sections 1.8 and 2.11): every keyframe gets seeds in its free grid cells, each initialised
// from a depth prior (the CNN's depth at the feature, or SVO's scene-depth prior); every later
// frame updates every seed by an epipolar search; a seed whose inverse-depth deviation falls
// under z_range / threshold (or, where `relative` says so, mu / relative_threshold) becomes a
// candidate map point; seeds die after max_n_kfs keyframes.
// Deterministic and single-threaded: the mapping thread (issue 7) calls it in order. The map
// may be shared with a tracker (shareMap): the filter then locks it only to read the keyframes'
// features and membership and to promote converged seeds, not during the epipolar searches.
#include <map>
#include <memory>
#include <mutex>
#include <vector>

#include <opencv2/core.hpp>

#include "cnnsvo/image/feature_detection.hpp"
#include "cnnsvo/map/map.hpp"
#include "cnnsvo/mapping/epipolar_matcher.hpp"
#include "cnnsvo/mapping/seed.hpp"

namespace cnnsvo::mapping {

enum class PriorKind { Cnn, Svo };
PriorKind parsePriorKind(const std::string& name);  // "cnn" or "svo"

// The seeds held to the relative convergence test (seed_convergence_relative).
enum class RelativeConvergence { None, CnnSeeds, All };
RelativeConvergence parseRelativeConvergence(const std::string& name);  // "none", "cnn" or "all"

struct DepthFilterOptions {
  PriorKind prior = PriorKind::Cnn;
  // A seed converges when sigma < z_range / convergence_threshold (seed_convergence_sigma2_thresh,
  // SVO 1.0: 200), or, if `relative` holds it, sigma < mu / relative_threshold.
  double convergence_threshold = 50;
  RelativeConvergence relative = RelativeConvergence::None;  // seed_convergence_relative
  double relative_threshold = 25;                                // seed_convergence_relative_thresh
  bool relativeTest(const Seed& seed) const;
  bool converges(const Seed& seed, const SeedUpdate& update) const;
  int max_n_kfs = 3;                  // seeds older than this many keyframes are dropped
  // New seeds: FAST + Shi-Tomasi in the free cells (as the tracker's detector).
  int cell_size = 30;
  int detector_levels = 4;
  int fast_threshold = 20;
  double min_corner_score = 30;
  // Seeds a keyframe gets at most, the best corners first: max_fts, as the tracker's detector.
  // SVO and CNN-SVO seed every free cell's corner; without the cap one of ten runs changed (five
  // rendered drives, both priors), and the tests' smaller scenes lost the re-fed keyframes' and
  // the CNN prior's lead (docs/BENCHMARKS.md, seventeenth session).
  int max_new_seeds = 200;
  EpipolarMatcherOptions matcher;
};

// The detector that finds a keyframe's new seeds (in its free cells).
image::DetectorOptions seedDetectorOptions(const DepthFilterOptions& options);

// A converged seed as it is handed to the map, for bookkeeping and tests.
struct ConvergedSeed {
  Seed seed;                         // its final state
  std::shared_ptr<map::MapPoint> point;
};

struct SeedUpdateStats {
  // updated: a measurement fused; failed_matches: searched and nothing like the patch (b + 1);
  // skipped: no measurement (out of view, or a search the geometry did not allow);
  // dropped: too old, its keyframe gone, or its interval no longer finite.
  int updated = 0, failed_matches = 0, dropped = 0, skipped = 0;
  // The seeds this call made candidate points, with their points. The filter keeps no record
  // of them: a caller that wants one (the convergence experiment) collects it; the mapper does
  // not, as a record of every seed ever grew by 19 KB per frame on a long drive.
  std::vector<ConvergedSeed> promoted;
  int converged() const { return int(promoted.size()); }
};

class DepthFilter {
 public:
  explicit DepthFilter(DepthFilterOptions options = {});
  // The mutex a tracker holds while it uses the map (none: the map is this thread's alone).
  void shareMap(std::mutex* map_mutex) { map_mutex_ = map_mutex; }

  // New seeds for `keyframe` in the cells not holding one of its features with a point or a
  // match of an older seed (from updateSeeds with this keyframe);
  // `depth` is its depth prior (CV_32FC1 z-depth, camera size; empty: none, every seed takes
  // the SVO prior). scene_depth_min is the value passed as d_min (SVO passes half the minimum
  // scene depth). Returns the number of new seeds.
  int addKeyframe(const std::shared_ptr<map::Frame>& keyframe, double scene_depth_median,
                  double scene_depth_min, const cv::Mat& depth);

  // Updates seeds with `frame` (tracked, with its pose): all of them, or only those of the
  // newest keyframe (re-feeding previous keyframes to new seeds). Converged seeds become
  // candidate points of `map` (with the observation in their keyframe).
  SeedUpdateStats updateSeeds(const map::Frame& frame, map::Map& map, bool newest_only = false);

  const std::vector<Seed>& seeds() const { return seeds_; }
  // Seeds of the CNN prior whose pixel in a given depth map held no positive finite depth (so
  // they took the SVO prior), since construction: many of them mean a broken depth source.
  int seedsWithoutDepthPrior() const { return seeds_without_depth_prior_; }
  // Seeds that took the CNN prior from a depth map, since construction.
  int seedsWithDepthPrior() const { return seeds_with_depth_prior_; }
  const DepthFilterOptions& options() const { return options_; }

 private:
  std::shared_ptr<map::Frame> keyframeOf(const Seed& s) const;
  std::shared_ptr<map::MapPoint> promote(const Seed& s, map::Map& map);

  DepthFilterOptions options_;
  std::vector<Seed> seeds_;
  std::vector<std::shared_ptr<map::Frame>> keyframes_;  // keyframes that still hold seeds
  // Where older seeds matched in a keyframe: SVO marks those grid cells occupied, so that the
  // keyframe's own seeds do not start again on the features already being followed. Kept from
  // the keyframe's update until its seeds are made (its depth prior may come later).
  std::map<int, std::vector<geometry::Vec2>> matched_in_keyframe_;
  int batch_counter_ = 0;
  int next_seed_id_ = 0;
  int seeds_without_depth_prior_ = 0;
  int seeds_with_depth_prior_ = 0;
  std::mutex* map_mutex_ = nullptr;
};

}  // namespace cnnsvo::mapping
