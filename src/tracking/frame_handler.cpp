#include "cnnsvo/tracking/frame_handler.hpp"

#include "cnnsvo/tracking/detector_options.hpp"

#include <algorithm>
#include <chrono>
#include <cmath>

#include "cnnsvo/error.hpp"
#include "cnnsvo/image/feature_detection.hpp"
#include "cnnsvo/tracking/keyframe_selection.hpp"
#include "cnnsvo/tracking/matcher.hpp"
#include "cnnsvo/tracking/pose_optimizer.hpp"
#include "cnnsvo/tracking/structure_optimizer.hpp"
#include "cnnsvo/tracking/tracking_quality.hpp"

namespace cnnsvo::tracking {

using geometry::SE3;

const char* stageName(Stage s) {
  switch (s) {
    case Stage::FirstFrame: return "first frame";
    case Stage::SecondFrame: return "second frame";
    case Stage::Default: return "default";
    case Stage::Relocalizing: return "relocalizing";
  }
  return "?";
}

const char* resultName(FrameResult r) {
  switch (r) {
    case FrameResult::Keyframe: return "keyframe";
    case FrameResult::NoKeyframe: return "frame";
    case FrameResult::Failure: return "failure";
  }
  return "?";
}

namespace {

using Clock = std::chrono::steady_clock;
double msSince(Clock::time_point t0) {
  return std::chrono::duration<double, std::milli>(Clock::now() - t0).count();
}

SparseAlignmentOptions alignmentOptions(const config::VoParameters& p, int iterations) {
  SparseAlignmentOptions o;
  o.max_level = p.klt_max_level;
  o.min_level = p.klt_min_level;
  o.max_iterations = iterations;
  o.plane_patches = p.sparse_img_align_plane_patches;
  return o;
}

ReprojectorOptions reprojectorOptions(const config::VoParameters& p) {
  ReprojectorOptions o;
  o.cell_size = p.grid_size;
  o.max_features = p.max_fts;
  o.max_keyframes = p.reproj_max_n_kfs;
  o.matcher.max_search_level = p.n_pyr_levels - 1;
  o.matcher.alignment.max_iterations = p.subpix_n_iter;
  return o;
}

FrameReport failure(FrameReport r, std::string why) {
  r.result = FrameResult::Failure;
  r.failure = std::move(why);
  return r;
}

}  // namespace

FrameHandler::FrameHandler(std::shared_ptr<const geometry::PinholeCamera> camera,
                           FrameHandlerOptions options, DepthSource depth)
    : camera_(std::move(camera)),
      options_(std::move(options)),
      depth_(std::move(depth)),
      reprojector_(camera_->width(), camera_->height(), reprojectorOptions(options_.parameters)),
      aligner_(alignmentOptions(options_.parameters, options_.parameters.sparse_img_align_iter)),
      // Initialisation and relocalisation align across larger baselines: SVO's 30 iterations.
      relocalization_aligner_(alignmentOptions(options_.parameters, 30)),
      klt_init_(options_.parameters, options_.detector_max_features) {
  config::validate(options_.parameters, options_.parameters.source);
  requireGridForTheFirstMap(camera_->width(), camera_->height(), options_);
}

int firstFrameMinFeatures(const FrameHandlerOptions& options) {
  // At least as many as the second frame must keep in view (CNN-SVO: 100 here and 120 there,
  // so a first keyframe of 100-119 points could only fail, restart and fail again).
  return std::max(options.first_frame_min_features, options.parameters.init_min_tracked);
}

void requireGridForTheFirstMap(int width, int height, const FrameHandlerOptions& options) {
  // One feature per grid cell: a grid of fewer cells than the first map needs points could
  // never start one (every frame would be lost).
  const image::FeatureGrid grid(width, height, options.parameters.grid_size);
  const int cells = grid.cols() * grid.rows(), needed = firstFrameMinFeatures(options);
  if (cells < needed)
    throw InputError(options.parameters.source, "grid_size / init_min_tracked",
                     "cells small enough for " + std::to_string(needed) + " features (one per cell; the first map " +
                         "needs init_min_tracked " + std::to_string(options.parameters.init_min_tracked) +
                         " and at least " + std::to_string(options.first_frame_min_features) + ") in a " +
                         std::to_string(width) + "x" + std::to_string(height) + " image, found " +
                         std::to_string(options.parameters.grid_size) + " px cells: " + std::to_string(cells) +
                         " cells");
}

int FrameHandler::firstFrameMinFeatures() const { return tracking::firstFrameMinFeatures(options_); }

FrameReport FrameHandler::addImage(const cv::Mat& image, double timestamp) {
  const config::VoParameters& p = options_.parameters;
  const int levels = std::max(p.n_pyr_levels, p.klt_max_level + 1);
  const auto t_pyramid = Clock::now();
  auto frame = std::make_shared<map::Frame>(next_frame_id_++, timestamp, camera_, image, levels);
  const double pyramid_ms = msSince(t_pyramid);
  FrameReport report;
  const Stage entered = stage_;
  switch (stage_) {
    case Stage::FirstFrame: report = processFirstFrame(frame); break;
    case Stage::SecondFrame: report = processSecondFrame(frame); break;
    case Stage::Default: report = processFrame(frame); break;
    case Stage::Relocalizing: report = relocalize(frame); break;
  }
  // A lost frame's matches are nothing to align to; but a frame that failed the second-frame
  // stage and restarted the initialisation is the new first keyframe, with its own features.
  if (report.result == FrameResult::Failure && !frame->isKeyframe()) frame->features().clear();
  // Tracked frames measure the seeds; the frames of a KLT start before its two views are solved
  // have no pose yet (the first frame's, as a placeholder) and no map to be tracked against.
  if (report.result == FrameResult::NoKeyframe && on_frame && !map_.empty()) on_frame(frame);
  report.frame_id = frame->id();
  report.T_world_cam = frame->T_world_cam();
  report.times.pyramid_ms = pyramid_ms;
  // Before the first keyframe a frame's pose is a placeholder (the last one's, the identity at
  // the start): the first keyframe's pose is where the motion starts, with no velocity, so that
  // the second frame searches its first step (alignFirstStep) instead of an "identity" one.
  // Once the map stands, a velocity is a motion measured between two tracked poses (CNN-SVO:
  // in tracked frames only). A lost frame's pose is the extrapolation, and a frame found again
  // by the closest keyframe follows one: the motion from it holds the extrapolation's error,
  // not the car's. A depth-prior recovery tracks the frame against the last one: measured.
  const bool unmeasured = report.result == FrameResult::Failure ||
                          report.recovery == FrameReport::Recovery::ClosestKeyframe;
  // A restarted first map starts from this frame as from a first one: no velocity (the motion
  // from the old map's last pose to this frame's unverified alignment is none to predict by).
  if (entered == Stage::FirstFrame || report.initialisation_restarted)
    motion_.restart(frame->T_cam_world());
  else if (entered != Stage::SecondFrame && unmeasured)
    motion_.moveTo(frame->T_cam_world());
  else
    motion_.update(frame->T_cam_world());
  last_frame_ = frame;
  return report;
}

Initialisation parseInitialisation(const std::string& name) {
  if (name == "depth") return Initialisation::DepthPrior;
  if (name == "klt") return Initialisation::KltHomography;
  throw InputError("--init", name, "depth (from the depth prior) or klt (SVO's KLT + homography)");
}

FrameReport FrameHandler::processFirstFrame(const std::shared_ptr<map::Frame>& frame) {
  if (options_.initialisation == Initialisation::KltHomography) return processFirstFrameKlt(frame);
  FrameReport report;
  report.stage = Stage::FirstFrame;
  // World = this camera; a frame before it (blank, no depth) keeps the identity too.
  frame->setPose(last_frame_ ? last_frame_->T_cam_world() : SE3());
  const int needed = firstFrameMinFeatures();
  int corners = 0;
  const int n = addPointsFromDepth(*frame, needed, &corners);
  report.new_points = n;
  if (corners < needed)
    return failure(report, "first frame: " + std::to_string(corners) + " corners in " +
                               std::to_string(options_.parameters.grid_size) + " px grid cells, need " +
                               std::to_string(needed));
  if (n < needed)
    return failure(report, "first frame: " + std::to_string(n) + " of " + std::to_string(corners) +
                               " corners with depth, need " + std::to_string(needed));
  map_.addKeyframe(frame);
  first_keyframe_ = frame;
  stage_ = Stage::SecondFrame;
  report.result = FrameResult::Keyframe;
  if (on_keyframe) on_keyframe(frame);
  return report;
}

FrameReport FrameHandler::processFirstFrameKlt(const std::shared_ptr<map::Frame>& frame) {
  FrameReport report;
  report.stage = Stage::FirstFrame;
  frame->setPose(last_frame_ ? last_frame_->T_cam_world() : SE3());
  if (!klt_init_.addFirstFrame(frame))
    return failure(report, "first frame: fewer than 100 features to track");
  stage_ = Stage::SecondFrame;
  // Not a keyframe yet: it joins the map with the second one, when its points exist.
  report.result = FrameResult::NoKeyframe;
  return report;
}

FrameReport FrameHandler::processSecondFrameKlt(const std::shared_ptr<map::Frame>& frame) {
  FrameReport report;
  report.stage = Stage::SecondFrame;
  const std::shared_ptr<map::Frame> first = klt_init_.firstFrame();
  frame->setPose(first->T_cam_world());  // until the two views are solved
  const KltInitResult r = klt_init_.addSecondFrame(*frame);
  report.reprojected_matches = r.tracked;
  if (r.kind == KltInitResult::Kind::NoKeyframe) {
    report.result = FrameResult::NoKeyframe;
    return report;
  }
  if (r.kind == KltInitResult::Kind::Failure) {
    // SVO resets: this frame starts the tracks again.
    const FrameReport restarted = restartInitialisation(frame);
    report.initialisation_restarted = true;
    return failure(report, r.why + (restarted.result == FrameResult::Failure
                                        ? "; restarting failed too: " + restarted.failure
                                        : "; initialisation restarted from this frame"));
  }
  frame->setPose(r.T_cur_ref * first->T_cam_world());
  for (size_t i = 0; i < r.points_ref.size(); ++i) {
    auto point = std::make_shared<map::MapPoint>();
    point->id = map_.newPointId();
    point->position_world = first->T_world_cam() * r.points_ref[i];
    first->addFeature(r.px_ref[i], 0, 0).point = point;
    frame->addFeature(r.px_cur[i], 0, 0).point = point;
  }
  map_.addKeyframe(first);
  first_keyframe_ = first;
  if (on_keyframe) on_keyframe(first);
  makeKeyframe(frame, report);
  report.new_points = int(r.points_ref.size());
  // The frames between the two views waited at the first pose: the velocity is the mean motion
  // per frame (the update after this frame takes it from here).
  const int frames = std::max(1, frame->id() - first->id());
  const SE3 step = SE3::exp(r.T_cur_ref.log() / double(frames));
  motion_.restart(step.inverse() * frame->T_cam_world());
  stage_ = Stage::Default;
  return report;
}

FrameReport FrameHandler::processSecondFrame(const std::shared_ptr<map::Frame>& frame) {
  if (options_.initialisation == Initialisation::KltHomography) return processSecondFrameKlt(frame);
  const config::VoParameters& p = options_.parameters;
  FrameReport report;
  report.stage = Stage::SecondFrame;
  const map::Frame& kf = *first_keyframe_;
  // The motion since the first keyframe grows frame by frame: the constant-velocity prior
  // keeps the alignment within its basin.
  const SE3 T_prior = motion_.predict();
  const auto t_align = Clock::now();
  const auto aligned = motion_.hasVelocity()
                           ? relocalization_aligner_.align(kf, *frame, T_prior * kf.T_world_cam())
                           : alignFirstStep(kf, *frame, T_prior * kf.T_world_cam());
  report.times.sparse_alignment_ms = msSince(t_align);
  report.sparse_alignment_features = aligned.features_used;
  frame->setPose(aligned.T_cur_ref * kf.T_cam_world());

  // CNN-SVO's acceptance: points still in view with a 10 px margin, and their displacement.
  std::vector<double> disparity;
  for (const map::Feature& f : kf.features()) {
    if (!f.observesMapPoint()) continue;  // not a deleted point, nor a converged seed's anchor
    const geometry::Vec3 c = frame->T_cam_world() * f.point->position_world;
    if (c.z() <= 0) continue;
    const geometry::Vec2 px = camera_->project(c);
    if (camera_->isInFrame(px, 10)) disparity.push_back((px - f.px).norm());
  }
  if (int(disparity.size()) < p.init_min_tracked) {
    FrameReport restarted = restartInitialisation(frame);
    if (restarted.result == FrameResult::Failure)
      restarted.failure = "initialisation: " + std::to_string(disparity.size()) +
                          " points in view, need " + std::to_string(p.init_min_tracked) + "; " +
                          restarted.failure;
    return restarted;
  }
  std::nth_element(disparity.begin(), disparity.begin() + long(disparity.size() / 2), disparity.end());
  const bool enough_motion = disparity[disparity.size() / 2] >= p.init_min_disparity;
  // Refined like any tracked frame (feature alignment, pose optimisation); it becomes keyframe
  // 2 once the points moved far enough. Or earlier, when its matches thinned out: the first
  // map's points carry the depth prior's errors, and the matches against the first keyframe
  // fall as the car moves on (docs/BENCHMARKS.md, eighth session); the second keyframe's own
  // points from the mapper then carry the tracking on, instead of a lost frame and a restart.
  FrameReport tracked = track(frame, frame->T_cam_world(), nullptr, enough_motion, /*keyframe_when_thin=*/true);
  tracked.stage = Stage::SecondFrame;
  tracked.sparse_alignment_features = aligned.features_used;
  tracked.times.sparse_alignment_ms = report.times.sparse_alignment_ms;
  if (tracked.result == FrameResult::Failure) {
    // SVO resets after a failure while initialising (resetAll); with a depth prior the frame
    // itself can start the map again at once. The frame still counts as lost: its pose is the
    // unverified alignment.
    frame->setPose(aligned.T_cur_ref * kf.T_cam_world());
    const FrameReport restarted = restartInitialisation(frame);
    tracked.new_points = restarted.new_points;
    tracked.initialisation_restarted = true;
    tracked.failure += restarted.result == FrameResult::Failure
                           ? "; restarting the initialisation failed too: " + restarted.failure
                           : "; initialisation restarted from this frame";
    return tracked;
  }
  if (enough_motion || tracked.result == FrameResult::Keyframe) stage_ = Stage::Default;
  return tracked;
}

SparseAlignmentResult FrameHandler::alignFirstStep(const map::Frame& kf, const map::Frame& frame,
                                                   const SE3& T_cur_kf_prior) const {
  // The first frame after the first keyframe has no velocity to predict from, and a car may
  // already have moved metres (3 m per frame at 110 km/h and 10 Hz): from the keyframe's own
  // pose the coarse level's 4x4 patches lose the peripheral points of a 1 m step, and the
  // alignment stops near the start with only the distant points agreeing. So it also starts
  // from forward steps along the keyframe's optical axis (metric: the first map's depth is the
  // depth prior's) and keeps the result with the lowest photometric error.
  constexpr double kForwardSteps_m[] = {0.0, 0.5, 1.0, 2.0, 3.0};
  std::optional<SparseAlignmentResult> best, from_prior;
  for (const double step : kForwardSteps_m) {
    const SE3 start = SE3(geometry::SO3(), geometry::Vec3(0, 0, -step)) * T_cur_kf_prior;
    SparseAlignmentResult r = relocalization_aligner_.align(kf, frame, start);
    if (!from_prior) from_prior = r;
    const bool usable = r.features_used >= std::max(1, (best ? best->features_used : 0) / 2);
    if (usable && (!best || r.final_rms < best->final_rms)) best = r;
  }
  // No start kept a patch in the image: the prior's attempt, whose few features fail the caller.
  return best ? *best : *from_prior;
}

FrameReport FrameHandler::restartInitialisation(const std::shared_ptr<map::Frame>& frame) {
  // The first keyframe is out of reach or could not be tracked: start again from this frame at
  // its estimated pose (the world stays the first camera).
  map_.reset();
  // Its matches from the failed tracking are of the discarded map's points, whose observations
  // name the discarded keyframes: the new first keyframe starts with its own features only.
  frame->features().clear();
  // Nor does the drop test compare the new map's first tracked frame with the old map's last
  // one (SVO resets num_obs_last_ with the map).
  last_matches_ = 0;
  stage_ = Stage::FirstFrame;
  last_frame_ = frame;  // processFirstFrame keeps the last pose: this frame's own
  FrameReport report = processFirstFrame(frame);
  report.initialisation_restarted = true;
  return report;
}

// CNN-SVO: the last motion repeated with the motion model; without it no velocity is kept, and
// every prior (a lost frame's pose too) is the last pose.
SE3 FrameHandler::posePrior() const {
  return options_.parameters.use_motion_model ? motion_.predict() : last_frame_->T_cam_world();
}

FrameReport FrameHandler::processFrame(const std::shared_ptr<map::Frame>& frame) {
  const SE3 T_prior = posePrior();
  FrameReport report =
      track(frame, T_prior, use_sparse_alignment_ ? last_frame_.get() : nullptr);
  if (report.result == FrameResult::Failure) {
    frame->setPose(posePrior());  // CNN-SVO: constant velocity while lost (with the motion model)
    stage_ = Stage::Relocalizing;
  }
  return report;
}

FrameReport FrameHandler::relocalize(const std::shared_ptr<map::Frame>& frame) {
  const SE3 T_prior = posePrior();
  frame->setPose(T_prior);
  FrameReport report;
  report.stage = Stage::Relocalizing;
  const auto recovered = [&](FrameReport r, FrameReport::Recovery how) {
    r.stage = Stage::Relocalizing;
    r.recovery = how;
    stage_ = Stage::Default;
    return r;
  };

  // SVO: align the closest keyframe to the frame, then track it as usual.
  if (const auto ref = map_.closestKeyframe(*frame)) {
    const auto t_align = Clock::now();
    const auto aligned = relocalization_aligner_.align(*ref, *frame, T_prior * ref->T_world_cam());
    report.times.sparse_alignment_ms = msSince(t_align);
    report.sparse_alignment_features = aligned.features_used;
    if (aligned.features_used > options_.relocalization_min_tracked) {
      FrameReport r = track(frame, aligned.T_cur_ref * ref->T_cam_world(), nullptr);
      r.times.sparse_alignment_ms += report.times.sparse_alignment_ms;
      r.sparse_alignment_features = report.sparse_alignment_features;
      if (r.result != FrameResult::Failure) return recovered(r, FrameReport::Recovery::ClosestKeyframe);
      frame->features().clear();
    }
  }
  // CNN-SVO: once features can be seen again, the last frame (at its extrapolated pose) gets
  // points from its depth prior, becomes a keyframe, and the frame is tracked against it. Not in
  // a map from SVO's KLT start: its scale is arbitrary, and points at the network's scale would
  // start a second map of another scale (SVO relocalises against the closest keyframe only).
  if (options_.initialisation == Initialisation::DepthPrior && last_frame_ && !last_frame_->isKeyframe()) {
    last_frame_->features().clear();
    const int n = addPointsFromDepth(*last_frame_, options_.parameters.init_min_tracked + 1);
    report.new_points = n;
    if (n > options_.parameters.init_min_tracked) {
      // This keyframe and the next fix the gauge of the map that starts here (the depth
      // prior's scale at the extrapolated pose); local BA holds them.
      last_frame_->setHoldsGauge(true);
      gauge_keyframe_pending_ = true;
      map_.addKeyframe(last_frame_);
      limitMapSize(*last_frame_);  // once skipped here, each recovery left one keyframe more
      if (on_keyframe) on_keyframe(last_frame_);
      last_matches_ = n;
      FrameReport r = track(frame, T_prior, last_frame_.get());
      r.new_points += n;
      if (r.result != FrameResult::Failure) return recovered(r, FrameReport::Recovery::DepthPrior);
      gauge_keyframe_pending_ = false;  // a later recovery starts its own
    } else {
      last_frame_->features().clear();
    }
  }
  frame->setPose(T_prior);
  return failure(report, "lost: pose extrapolated with constant velocity");
}

FrameReport FrameHandler::track(const std::shared_ptr<map::Frame>& frame, const SE3& T_prior,
                                const map::Frame* alignment_ref, std::optional<bool> keyframe,
                                bool keyframe_when_thin) {
  const config::VoParameters& p = options_.parameters;
  FrameReport report;
  report.stage = stage_;
  frame->setPose(T_prior);
  if (alignment_ref) {
    const auto t_align = Clock::now();
    const auto aligned = aligner_.align(*alignment_ref, *frame, T_prior * alignment_ref->T_world_cam());
    report.times.sparse_alignment_ms = msSince(t_align);
    report.sparse_alignment_features = aligned.features_used;
    // Too few points in the last frame (its keyframe's seeds are still on their way, or it was
    // barely tracked): the alignment is not trusted and the prior stands. CNN-SVO fails the
    // frame here; the reprojection below, over every overlapping keyframe, decides instead.
    if (aligned.features_used >= p.quality_min_fts)
      frame->setPose(aligned.T_cur_ref * alignment_ref->T_cam_world());
  }

  const auto t_reproject = Clock::now();
  const ReprojectionResult reprojected = reprojector_.reprojectMap(*frame, map_);
  report.times.reprojection_ms = msSince(t_reproject);
  if (reprojected.matches < p.quality_min_fts) {
    use_sparse_alignment_ = false;
    report.reprojected_matches = reprojected.matches;
    return failure(report, "reprojection matched " + std::to_string(reprojected.matches) +
                               " points, need " + std::to_string(p.quality_min_fts));
  }

  const auto t_optimize = Clock::now();
  const int remaining = removeOutliersAfterPoseOptimization(*frame, report);
  report.reprojected_matches = remaining;
  if (remaining < options_.pose_min_observations) {
    report.times.optimization_ms = msSince(t_optimize);
    return failure(report, "pose optimisation kept " + std::to_string(remaining) + " points");
  }
  StructureOptimizationOptions so;
  so.max_points = p.structureoptim_max_pts;
  so.max_iterations = p.structureoptim_num_iter;
  optimizeStructure(*frame, so);
  report.times.optimization_ms = msSince(t_optimize);

  const TrackingQualityOptions q{p.quality_min_fts, p.quality_max_drop_fts, p.max_fts};
  const bool thin = trackingQuality(remaining, last_matches_, q) == TrackingQuality::Insufficient;
  const int matches_before = last_matches_;
  last_matches_ = remaining;  // the next drop test compares with this frame, tracked or not (SVO)
  // The second frame (above) becomes a keyframe instead, also with fewer than quality_min_fts
  // matches (at least pose_min_observations were kept): the first map's points carry the depth
  // prior's errors, and its matches can fall below 50 before the car has moved far (scene 8
  // once kept 42; test MonocularVo.ThinningTracking...). A lost frame would restart the map,
  // frame after frame with a poor prior (Apps.MainProgramRunsTheVulkanNetwork, random weights:
  // 16 of 20 frames lost that way); keyframe 2's own seeds carry the tracking.
  if (thin && !keyframe_when_thin)
    return failure(report, "tracking quality: " + std::to_string(remaining) + " matches after " +
                               std::to_string(matches_before));
  use_sparse_alignment_ = true;

  report.result = FrameResult::NoKeyframe;
  // CNN-SVO's "few matches" keyframe counts the reprojector's matches (before the outliers).
  if (thin || keyframe.value_or(needKeyframe(*frame, reprojected.matches))) makeKeyframe(frame, report);
  return report;
}

int FrameHandler::removeOutliersAfterPoseOptimization(map::Frame& frame, FrameReport& report) {
  const config::VoParameters& p = options_.parameters;
  std::vector<PoseObservation> observations;
  std::vector<size_t> index;
  auto& features = frame.features();
  for (size_t i = 0; i < features.size(); ++i) {
    if (!features[i].point) continue;
    const geometry::Vec3& b = features[i].bearing;
    // No level weights (SVO scales errors by 1 / 2^level): the matcher aligns on the finest
    // usable level, and weighting its few coarse matches measured worse (median error 24.5 mm
    // instead of 19.8 mm on the 100-frame drive at 10 m/s).
    observations.push_back({features[i].point->position_world, b.head<2>() / b.z()});
    index.push_back(i);
  }
  PoseOptimizationOptions po;
  po.max_iterations = p.poseoptim_num_iter;
  po.outlier_threshold_px = p.poseoptim_thresh;
  const auto result = optimizePose(frame.T_cam_world(), observations, camera_->fx(), po);
  frame.setPose(result.T_cam_world);
  report.outliers = result.outliers;
  // An outlier's feature is dropped from this frame only (SVO: its point reference is reset).
  std::vector<map::Feature> kept;
  kept.reserve(features.size());
  for (size_t k = 0; k < index.size(); ++k)
    if (result.inlier[k]) kept.push_back(std::move(features[index[k]]));
  features = std::move(kept);
  return int(features.size());
}

bool FrameHandler::needKeyframe(const map::Frame& frame, int matches) const {
  const config::VoParameters& p = options_.parameters;
  const auto depth = frame.sceneDepth();
  if (!depth) return true;
  std::vector<geometry::Vec3> centres;
  for (const auto& kf : map_.overlappingKeyframes(frame, p.reproj_max_n_kfs))
    centres.push_back(kf->cameraCentreWorld());
  KeyframeSelectionOptions o;
  o.min_distance = p.kfselect_mindist;
  o.min_matches = p.min_num_features_kf;
  return needNewKeyframe(frame.T_cam_world(), centres, depth->median, matches, o);
}

void FrameHandler::makeKeyframe(const std::shared_ptr<map::Frame>& frame, FrameReport& report) {
  const auto t_keyframe = Clock::now();
  if (gauge_keyframe_pending_) frame->setHoldsGauge(true);
  gauge_keyframe_pending_ = false;
  if (options_.tracking_only) report.new_points += addPointsFromDepth(*frame);
  map_.addKeyframe(frame);
  limitMapSize(*frame);
  report.result = FrameResult::Keyframe;
  if (on_keyframe) on_keyframe(frame);
  report.times.keyframe_ms = msSince(t_keyframe);
}

void FrameHandler::limitMapSize(const map::Frame& newest) {
  const int max_kfs = options_.parameters.max_n_kfs;
  while (max_kfs > 2 && int(map_.size()) > max_kfs) map_.removeFarthestKeyframe(newest.cameraCentreWorld());
}

int FrameHandler::addPointsFromDepth(map::Frame& frame, int min_points, int* corners_found) {
  if (corners_found) *corners_found = 0;
  if (!depth_ && !corners_found) return 0;  // nothing to add, nobody asking for the count
  image::FeatureGrid grid(camera_->width(), camera_->height(), options_.parameters.grid_size);
  for (const map::Feature& f : frame.features())
    if (f.point) grid.occupy(f.px);
  // The next frames see these points at about this frame's scale, where the matcher refuses
  // corners of level 2 and coarser (kRefusedMagnificationLevels): the points come from the
  // levels it can track.
  image::DetectorOptions detector = detectorOptions(options_.parameters, options_.detector_max_features);
  detector.levels = std::min(detector.levels, kRefusedMagnificationLevels);
  const std::vector<image::Corner> corners = image::detectFeatures(frame.pyramid(), detector, grid);
  if (corners_found) *corners_found = int(corners.size());
  // Too few corners to be enough points (a blank or over-exposed frame): the tracker would wait
  // for the network for nothing.
  if (int(corners.size()) < min_points || !depth_) return 0;
  const cv::Mat depth = depth_(frame);
  if (depth.empty()) return 0;
  if (depth.type() != CV_32FC1 || depth.cols != camera_->width() || depth.rows != camera_->height())
    throw InputError("depth prior of frame " + std::to_string(frame.id()), "depth map",
                     "CV_32FC1 of " + std::to_string(camera_->width()) + "x" +
                         std::to_string(camera_->height()));
  int n = 0;
  for (const image::Corner& c : corners) {
    const int u = std::clamp(int(std::lround(c.px.x())), 0, depth.cols - 1);
    const int v = std::clamp(int(std::lround(c.px.y())), 0, depth.rows - 1);
    const float z = depth.at<float>(v, u);
    if (!std::isfinite(z) || z <= 0.0f) continue;  // sky, unknown
    map::Feature& f = frame.addFeature(c.px, c.level, c.score);
    auto point = std::make_shared<map::MapPoint>();
    point->id = map_.newPointId();
    point->position_world = frame.T_world_cam() * (f.bearing * (double(z) / f.bearing.z()));
    f.point = std::move(point);
    ++n;
  }
  return n;
}

}  // namespace cnnsvo::tracking
