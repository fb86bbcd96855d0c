#pragma once
// The mapper (the mapping thread's work, issue 7 runs it on its own thread): keyframes with
// their depth maps start seeds, every tracked frame updates them, converged seeds become
// candidate points the tracker can match, and a keyframe that observes a candidate promotes it
// (Map::addKeyframe). The previous keyframes are fed to each new keyframe's seeds right away,
// in order (CNN-SVO re-feeds them through a queue the thread may clear: a race it does not
// have here). Where CNN-SVO differs otherwise, deliberately: its re-fed copies update every
// seed (here only the new keyframe's: the older seeds were measured by those keyframes
// already), it starts re-feeding after five keyframes (here from the second), and it may
// promote a seed that converged meanwhile with one observation (here a candidate waits for
// the next keyframe, as any other).
#include <memory>
#include <mutex>

#include "cnnsvo/config/vo_parameters.hpp"
#include "cnnsvo/mapping/bundle_adjustment.hpp"
#include "cnnsvo/mapping/depth_filter.hpp"

namespace cnnsvo::mapping {

struct MapperOptions {
  DepthFilterOptions filter;
  int core_n_kfs_df = 5;  // previous keyframes re-fed to new seeds
  // Local bundle adjustment on every keyframe, before its seeds are made (CNN-SVO's order):
  // the keyframe and the overlapping keyframes projecting the most points into it (SVO's
  // setCoreKfs, coreKeyframes), core_n_kfs in all. Off when
  // ba.max_iterations is 0 (loba_num_iter).
  int core_n_kfs = 5;
  // The overlapping keyframes the core is chosen from, nearest first (the reprojector's
  // reproj_max_n_kfs, whose overlap list SVO's setCoreKfs ranks).
  int core_candidates = 20;
  BundleAdjustmentOptions ba;
};

struct MapperStats {
  int keyframes = 0, frames = 0, seeds_created = 0, seeds_converged = 0, refeed_updates = 0;
  // CNN prior: seeds that took the network's depth, and seeds of a keyframe with a depth map
  // whose pixel held no valid depth (they took the SVO prior, as do all the seeds of a keyframe
  // that got no depth map: seeds_created minus the two).
  int seeds_with_depth_prior = 0;
  int seeds_without_depth_prior = 0;
  int ba_runs = 0, ba_outliers_removed = 0, replayed_frames = 0;
  // Depth maps that came before their keyframe's keyframeAdded: the order the threaded system
  // must keep was broken (the seeds then miss the keyframe's BA and its matches of older seeds).
  int depth_before_keyframe = 0;
  // Keyframes seeded after a newer one (threaded: the newer one's request was dropped and its
  // SVO-prior seeds made at once, while this one's depth map was in the network). The newer
  // keyframes are among the frames replayed for it, not re-fed as well.
  int depth_out_of_order = 0;
  std::vector<double> ba_ms;      // per run
  std::vector<double> seeding_ms; // per keyframeDepth: new seeds, re-fed keyframes, replay
  std::vector<double> update_ms;  // per addFrame: every seed measured in the frame
};

class Mapper {
 public:
  Mapper(map::Map& map, MapperOptions options);

  // A new keyframe (already in the map, with its pose and tracked points) and its depth prior
  // (CV_32FC1 z-depth of the camera's size, or empty for the SVO prior): keyframeAdded then
  // keyframeDepth, in order (the synchronous flow).
  void addKeyframe(const std::shared_ptr<map::Frame>& keyframe, const cv::Mat& depth);
  // The two halves, for the threaded system where the depth arrives later: the keyframe joins
  // (local BA, it measures the older seeds) ...
  void keyframeAdded(const std::shared_ptr<map::Frame>& keyframe);
  // ... and, once its depth prior is there, gets its seeds, which are then updated with the
  // previous keyframes and with `frames_since` (frames tracked after it, oldest first), so a
  // late depth map loses no measurement.
  void keyframeDepth(const std::shared_ptr<map::Frame>& keyframe, const cv::Mat& depth,
                     const std::vector<std::shared_ptr<map::Frame>>& frames_since = {});
  // A tracked frame that is not a keyframe.
  void addFrame(const std::shared_ptr<map::Frame>& frame);

  // The map is shared with a tracker that holds `map_mutex` while it uses it (none: the map is
  // this thread's alone). The mapper then locks it only to read what it needs and to write its
  // results (promoted seeds, BA's poses, points and outliers), not while it searches epipolar
  // lines or Ceres solves, so the tracker waits for milliseconds, not for a BA.
  void shareMap(std::mutex* map_mutex);

  // The filter's state: for a mapper without a thread of its own, or after the thread ended.
  const DepthFilter& depthFilter() const { return filter_; }
  MapperStats stats() const;  // a copy: another thread may read it during a run

 private:
  map::Map& map_;
  std::mutex* map_mutex_ = nullptr;
  mutable std::mutex stats_mutex_;
  MapperOptions options_;
  DepthFilter filter_;
  std::vector<std::shared_ptr<map::Frame>> recent_keyframes_;  // added, by id, newest last
  int last_added_keyframe_ = -1;  // id of the newest keyframe keyframeAdded has seen
  int last_seeded_keyframe_ = -1;  // and keyframeDepth
  MapperStats stats_;
};

// Mapper options from the VO parameters (grid, detector, convergence threshold, seed
// lifetime, re-fed keyframes) and the prior.
MapperOptions mapperOptions(const config::VoParameters& p, PriorKind prior);

}  // namespace cnnsvo::mapping
