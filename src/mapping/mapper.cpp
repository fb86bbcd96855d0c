#include "cnnsvo/mapping/mapper.hpp"

#include <algorithm>
#include <chrono>
#include <optional>

namespace cnnsvo::mapping {

namespace {
double msSince(std::chrono::steady_clock::time_point start) {
  return std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - start).count();
}
}  // namespace

MapperOptions mapperOptions(const config::VoParameters& p, PriorKind prior) {
  MapperOptions o;
  o.filter.prior = prior;
  o.filter.convergence_threshold = p.seed_convergence_sigma2_thresh;
  o.filter.relative = parseRelativeConvergence(p.seed_convergence_relative);
  o.filter.relative_threshold = p.seed_convergence_relative_thresh;
  o.filter.max_n_kfs = p.seed_max_n_kfs;
  o.filter.cell_size = p.grid_size;
  o.filter.detector_levels = p.n_pyr_levels;
  o.filter.fast_threshold = p.fast_threshold;
  o.filter.min_corner_score = p.triang_min_corner_score;
  o.filter.matcher.max_search_level = p.n_pyr_levels - 1;
  o.core_n_kfs_df = p.core_n_kfs_df;
  o.core_n_kfs = p.core_n_kfs;
  o.core_candidates = p.reproj_max_n_kfs;
  o.ba.max_iterations = p.loba_num_iter;
  o.ba.huber_px = p.loba_thresh * p.loba_robust_huber_width;
  o.ba.outlier_px = p.loba_thresh;
  return o;
}

Mapper::Mapper(map::Map& map, MapperOptions options)
    : map_(map), options_(options), filter_(options.filter) {}

void Mapper::shareMap(std::mutex* map_mutex) {
  map_mutex_ = map_mutex;
  filter_.shareMap(map_mutex);
}

MapperStats Mapper::stats() const {
  std::lock_guard<std::mutex> lock(stats_mutex_);
  return stats_;
}

void Mapper::addKeyframe(const std::shared_ptr<map::Frame>& keyframe, const cv::Mat& depth) {
  keyframeAdded(keyframe);
  keyframeDepth(keyframe, depth);
}

void Mapper::keyframeAdded(const std::shared_ptr<map::Frame>& keyframe) {
  last_added_keyframe_ = std::max(last_added_keyframe_, keyframe->id());
  // By id, the newest last. More than core_n_kfs_df are kept: a keyframe seeded late (its depth
  // map came after newer keyframes) still finds the ones before it.
  recent_keyframes_.insert(std::upper_bound(recent_keyframes_.begin(), recent_keyframes_.end(), keyframe,
                                            [](const auto& a, const auto& b) { return a->id() < b->id(); }),
                           keyframe);
  while (recent_keyframes_.size() > 4 * size_t(std::max(options_.core_n_kfs_df, 1)))
    recent_keyframes_.erase(recent_keyframes_.begin());
  std::optional<BundleAdjustmentResult> ba;
  if (options_.ba.max_iterations > 0) {
    // The map is locked to read the problem and to write the result, not while Ceres solves.
    std::unique_ptr<LocalBundleAdjustment> problem;
    {
      const auto lock = map::lockIfShared(map_mutex_);
      // A keyframe the map no longer holds (the tracker restarted the first map while its
      // event was queued) has no core to adjust: its points are the discarded map's.
      if (map_.size() >= 2 && map_.contains(keyframe.get()))
        problem = std::make_unique<LocalBundleAdjustment>(
            coreKeyframes(keyframe, map_, options_.core_n_kfs, options_.core_candidates), map_,
            options_.ba);
    }
    if (problem) {
      problem->solve();
      const auto lock = map::lockIfShared(map_mutex_);
      ba = problem->writeBack(map_);
    }
  }
  // The keyframe measures the older seeds first (SVO updateSeeds before initializeSeeds).
  const int converged = filter_.updateSeeds(*keyframe, map_).converged();
  std::lock_guard<std::mutex> lock(stats_mutex_);
  ++stats_.keyframes;
  if (ba) {
    ++stats_.ba_runs;
    stats_.ba_outliers_removed += ba->outliers_removed;
    stats_.ba_ms.push_back(ba->solve_ms);
  }
  stats_.seeds_converged += converged;
}

void Mapper::keyframeDepth(const std::shared_ptr<map::Frame>& keyframe, const cv::Mat& depth,
                           const std::vector<std::shared_ptr<map::Frame>>& frames_since) {
  const auto start = std::chrono::steady_clock::now();
  const bool before_keyframe = keyframe->id() > last_added_keyframe_;
  const bool out_of_order = keyframe->id() < last_seeded_keyframe_;
  last_seeded_keyframe_ = std::max(last_seeded_keyframe_, keyframe->id());
  std::optional<map::Frame::SceneDepth> scene;
  {
    const auto lock = map::lockIfShared(map_mutex_);  // the points' positions are the map's
    scene = keyframe->sceneDepth();
  }
  // Without tracked points (should not happen after initialisation) the prior has no scale.
  const double median = scene ? scene->median : 10.0, min = scene ? scene->min : 1.0;
  const int created = filter_.addKeyframe(keyframe, median, 0.5 * min, depth);
  int converged = 0, refeed_updates = 0;
  // The core_n_kfs_df keyframes before this one, oldest first, whether or not they are seeded
  // yet; a newer one (its seeds made first, threaded) measures these seeds once, as one of the
  // frames since.
  const auto end = std::lower_bound(recent_keyframes_.begin(), recent_keyframes_.end(), keyframe->id(),
                                    [](const auto& k, int id) { return k->id() < id; });
  const auto refed = std::min(end - recent_keyframes_.begin(), long(std::max(options_.core_n_kfs_df, 0)));
  for (auto k = end - refed; k != end; ++k) {
    // Only a keyframe the map still holds. Not one of a map the tracker gave up (a restarted
    // initialisation): its pose is the one that failed, and the new map's seeds are not its
    // business. This also skips one the map-size limit removed (the farthest from the newest,
    // rarely among the last five); the 13 benchmark scenes ran identically with the check.
    bool in_map = false;
    {
      const auto lock = map::lockIfShared(map_mutex_);
      in_map = map_.contains(k->get());
    }
    if (!in_map) continue;
    const auto s = filter_.updateSeeds(**k, map_, /*newest_only=*/true);
    converged += s.converged();
    refeed_updates += s.updated;
  }
  for (const auto& f : frames_since) converged += filter_.updateSeeds(*f, map_, /*newest_only=*/true).converged();
  std::lock_guard<std::mutex> lock(stats_mutex_);
  stats_.depth_before_keyframe += before_keyframe;
  stats_.depth_out_of_order += out_of_order;
  stats_.seeds_created += created;
  stats_.seeds_with_depth_prior = filter_.seedsWithDepthPrior();
  stats_.seeds_without_depth_prior = filter_.seedsWithoutDepthPrior();
  stats_.seeds_converged += converged;
  stats_.refeed_updates += refeed_updates;
  stats_.replayed_frames += int(frames_since.size());
  stats_.seeding_ms.push_back(msSince(start));
}

void Mapper::addFrame(const std::shared_ptr<map::Frame>& frame) {
  const auto start = std::chrono::steady_clock::now();
  const int converged = filter_.updateSeeds(*frame, map_).converged();
  std::lock_guard<std::mutex> lock(stats_mutex_);
  ++stats_.frames;
  stats_.seeds_converged += converged;
  stats_.update_ms.push_back(msSince(start));
}

}  // namespace cnnsvo::mapping
