#include "cnnsvo/mapping/depth_filter.hpp"

#include <algorithm>
#include <cmath>

#include "cnnsvo/error.hpp"
#include "cnnsvo/image/feature_detection.hpp"

namespace cnnsvo::mapping {

image::DetectorOptions seedDetectorOptions(const DepthFilterOptions& options) {
  image::DetectorOptions d;
  d.cell_size = options.cell_size;
  d.levels = options.detector_levels;
  d.fast_threshold = options.fast_threshold;
  d.min_score = options.min_corner_score;
  d.max_features = options.max_new_seeds;
  return d;
}

PriorKind parsePriorKind(const std::string& name) {
  if (name == "cnn") return PriorKind::Cnn;
  if (name == "svo") return PriorKind::Svo;
  throw InputError("--prior", name, "cnn or svo");
}

RelativeConvergence parseRelativeConvergence(const std::string& name) {
  if (name == "none") return RelativeConvergence::None;
  if (name == "cnn") return RelativeConvergence::CnnSeeds;
  if (name == "all") return RelativeConvergence::All;
  throw InputError("seed_convergence_relative", name, "none, cnn or all");
}

bool DepthFilterOptions::relativeTest(const Seed& seed) const {
  return relative == RelativeConvergence::All || (relative == RelativeConvergence::CnnSeeds && seed.from_depth_prior);
}

bool DepthFilterOptions::converges(const Seed& seed, const SeedUpdate& update) const {
  const bool rel = relativeTest(seed);
  return convergesWith(seed, update, rel ? relative_threshold : convergence_threshold, rel);
}

DepthFilter::DepthFilter(DepthFilterOptions options) : options_(options) {}

std::shared_ptr<map::Frame> DepthFilter::keyframeOf(const Seed& s) const {
  for (const auto& kf : keyframes_)
    if (kf->id() == s.keyframe_id) return kf;
  return nullptr;
}

int DepthFilter::addKeyframe(const std::shared_ptr<map::Frame>& keyframe, double scene_depth_median,
                             double scene_depth_min, const cv::Mat& depth) {
  const auto& cam = keyframe->camera();
  if (!depth.empty() && (depth.type() != CV_32FC1 || depth.cols != cam.width() || depth.rows != cam.height()))
    throw InputError("depth prior of keyframe " + std::to_string(keyframe->id()), "depth map",
                     "CV_32FC1 of " + std::to_string(cam.width()) + "x" + std::to_string(cam.height()));
  ++batch_counter_;
  image::FeatureGrid grid(cam.width(), cam.height(), options_.cell_size);
  {
    const auto lock = map::lockIfShared(map_mutex_);  // the keyframe's features are the map's
    for (const map::Feature& f : keyframe->features())
      if (f.point) grid.occupy(f.px);
  }
  for (const geometry::Vec2& px : matched_in_keyframe_[keyframe->id()]) grid.occupy(px);
  // This keyframe's matches are used. Only its own: an older keyframe may still be seeded after
  // it (threaded, its depth map came late) and needs its record then.
  matched_in_keyframe_.erase(keyframe->id());
  const image::DetectorOptions d = seedDetectorOptions(options_);
  const SeedPrior svo = svoPrior(scene_depth_median, scene_depth_min);
  int added = 0;
  for (const image::Corner& c : image::detectFeatures(keyframe->pyramid(), d, grid)) {
    Seed s;
    s.id = next_seed_id_++;
    s.keyframe_id = keyframe->id();
    s.batch_id = batch_counter_;
    s.px = c.px;
    s.bearing = cam.unproject(c.px);
    s.level = c.level;
    SeedPrior prior = svo;
    if (options_.prior == PriorKind::Cnn && !depth.empty()) {
      // The depth map holds z-depth; the seed lives on the bearing: d = z / f_z.
      // The nearest pixel (centres at integers, as the pyramid's): truncating, as CNN-SVO does,
      // takes the neighbour for fractions over a half, at a depth edge the other surface.
      const int u = std::clamp(int(std::lround(c.px.x())), 0, depth.cols - 1);
      const int v = std::clamp(int(std::lround(c.px.y())), 0, depth.rows - 1);
      const float z = depth.at<float>(v, u);
      if (std::isfinite(z) && z > 0) {
        prior = cnnPrior(double(z) / s.bearing.z(), scene_depth_min);
        s.from_depth_prior = true;
        ++seeds_with_depth_prior_;
      } else {
        ++seeds_without_depth_prior_;
      }
    }
    s.mu = prior.mu;
    s.sigma2 = prior.sigma2;
    s.z_range = prior.z_range;
    seeds_.push_back(s);
    ++added;
  }
  keyframes_.push_back(keyframe);
  return added;
}

SeedUpdateStats DepthFilter::updateSeeds(const map::Frame& frame, map::Map& map, bool newest_only) {
  SeedUpdateStats stats;
  const auto& cam = frame.camera();
  const double px_error_angle = pixelErrorAngle(cam.fx());
  std::vector<Seed> kept;
  kept.reserve(seeds_.size());
  // Whether the map still holds a seed's keyframe, asked once per keyframe (the seeds come
  // from a handful) under the map's lock; the searches then read only the frames' images and
  // poses: the tracker writes no frame it has handed to the mapper (a frame is sent once it is
  // tracked or made a keyframe; only lost frames, never sent, are changed later), and BA writes
  // keyframe poses on this thread.
  std::vector<std::pair<const map::Frame*, bool>> in_map;
  {
    const auto lock = map::lockIfShared(map_mutex_);
    for (const auto& kf : keyframes_) in_map.emplace_back(kf.get(), map.contains(kf.get()));
  }
  const auto inMap = [&](const map::Frame* kf) {
    for (const auto& [k, held] : in_map)
      if (k == kf) return held;
    return false;
  };
  std::vector<Seed> converged_now;
  for (Seed& s : seeds_) {
    if (newest_only && s.batch_id != batch_counter_) {
      kept.push_back(s);
      continue;
    }
    if (batch_counter_ - s.batch_id > options_.max_n_kfs) {
      ++stats.dropped;
      continue;
    }
    const auto kf = keyframeOf(s);
    if (!kf || kf->id() == frame.id()) {  // a keyframe does not measure its own seeds
      kept.push_back(s);
      continue;
    }
    if (!inMap(kf.get())) {  // the map dropped its keyframe: it could anchor no point
      ++stats.dropped;
      continue;
    }
    const geometry::SE3 T_ref_cur = kf->T_cam_world() * frame.T_world_cam();
    const geometry::Vec3 xyz_cur = T_ref_cur.inverse() * (s.bearing / s.mu);
    if (xyz_cur.z() < 0.0 || !cam.isInFrame(cam.project(xyz_cur))) {
      ++stats.skipped;
      kept.push_back(s);
      continue;
    }
    const auto search = findEpipolarMatchDirect(*kf, frame, s.px, s.bearing, s.level, 1.0 / s.mu,
                                                s.searchMinDepth(), s.searchMaxDepth(),
                                                options_.matcher);
    if (search.failure == EpipolarFailure::NotSearched) {
      // No measurement (SVO counts these as outliers too): a segment the geometry allowed no
      // search of, or a match whose rays were too nearly parallel for a depth.
      ++stats.skipped;
      kept.push_back(s);
      continue;
    }
    if (search.failure == EpipolarFailure::NoMatch) {
      s.b += 1;  // searched and nothing like the patch: an outlier (SVO)
      ++stats.failed_matches;
      kept.push_back(s);
      continue;
    }
    const auto& match = search.match;
    if (frame.isKeyframe() && !newest_only) matched_in_keyframe_[frame.id()].push_back(match->px_cur);
    const double z = match->depth;
    const double tau_inv = inverseDepthTau(T_ref_cur, s.bearing, z, px_error_angle);
    const SeedUpdate update = updateSeed(s, 1.0 / z, tau_inv * tau_inv);
    if (update.applied) ++stats.updated;
    if (!std::isfinite(s.searchMinDepth())) {
      ++stats.dropped;
      continue;
    }
    if (options_.converges(s, update)) {
      converged_now.push_back(s);
      continue;
    }
    kept.push_back(s);
  }
  seeds_ = std::move(kept);
  if (!converged_now.empty()) {
    const auto lock = map::lockIfShared(map_mutex_);
    for (const Seed& s : converged_now) {
      // The tracker may have dropped the keyframe during the searches.
      if (map.contains(keyframeOf(s).get())) {
        stats.promoted.push_back({s, promote(s, map)});
      } else {
        ++stats.dropped;
      }
    }
  }
  // Keyframes whose seeds are all gone are released.
  keyframes_.erase(std::remove_if(keyframes_.begin(), keyframes_.end(),
                                  [&](const auto& kf) {
                                    return std::none_of(seeds_.begin(), seeds_.end(), [&](const Seed& s) {
                                      return s.keyframe_id == kf->id();
                                    });
                                  }),
                   keyframes_.end());
  return stats;
}

std::shared_ptr<map::MapPoint> DepthFilter::promote(const Seed& s, map::Map& map) {
  // The seed's keyframe is in the map: updateSeeds dropped the seeds of those it no longer holds
  // (a point's observation must not outlive its keyframe).
  const auto kf = keyframeOf(s);
  map::Feature& f = kf->addFeature(s.px, s.level, 0.0);
  auto point = std::make_shared<map::MapPoint>();
  point->id = map.newPointId();
  point->position_world = kf->T_world_cam() * (s.bearing / s.mu);
  point->type = map::PointType::Candidate;
  point->observations.push_back({kf.get(), int(kf->features().size()) - 1});
  f.point = point;
  map.candidates().push_back(point);
  return point;
}

}  // namespace cnnsvo::mapping
