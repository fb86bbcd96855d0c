#pragma once
// The tracking front end for one camera (rpg_svo FrameHandlerMono with CNN-SVO's changes,
// reference sections 1.6, 1.7, 1.9 and 2.14): every image goes through the stage it is in.
//
//   FirstFrame    features of the first image get 3-D points from its depth prior (the
//                 CNN-SVO initialisation); it becomes keyframe 1 with pose identity (world =
//                 first camera).
//   SecondFrame   each next image is aligned to keyframe 1 by sparse image alignment; once at
//                 least init_min_tracked points stay in view and their median displacement is
//                 init_min_disparity px, the map points are matched into it and it becomes
//                 keyframe 2.
//   Default       prior (constant velocity or last pose) -> sparse image alignment against the
//                 last frame -> map reprojection with feature alignment -> pose optimisation
//                 -> structure optimisation -> tracking quality -> keyframe decision.
//   Relocalizing  after a failure: the pose is extrapolated with constant velocity; SVO's
//                 relocalisation (align the closest keyframe, then track) is tried, then
//                 CNN-SVO's recovery (the last frame gets new points from its depth prior and
//                 becomes a keyframe, then the frame is tracked against it).
//
// Points of new keyframes come either from the mapping side (the depth filter, issue 6, through
// the keyframe callback) or, in tracking-only mode, from the depth source directly, so tracking
// can be judged alone with exact depth.
#include <functional>
#include <memory>
#include <optional>
#include <string>

#include <opencv2/core.hpp>

#include "cnnsvo/config/vo_parameters.hpp"
#include "cnnsvo/map/map.hpp"
#include "cnnsvo/tracking/klt_homography_init.hpp"
#include "cnnsvo/tracking/motion_model.hpp"
#include "cnnsvo/tracking/reprojector.hpp"
#include "cnnsvo/tracking/sparse_image_alignment.hpp"

namespace cnnsvo::tracking {

enum class Stage { FirstFrame, SecondFrame, Default, Relocalizing };
const char* stageName(Stage s);

enum class FrameResult {
  Keyframe,    // tracked and made a keyframe
  NoKeyframe,  // tracked (or, in the first stages, waiting for enough points or motion)
  Failure,     // not tracked: the pose is the constant-velocity extrapolation
};
const char* resultName(FrameResult r);

// Where a frame's tracking time went [ms, wall]: the image pyramid, sparse image alignment,
// map reprojection with feature alignment, pose and structure optimisation, and making a
// keyframe (its new points in tracking-only mode, the keyframe callback). The rest (frame
// handling, the constant-velocity model) is addImage's total minus these.
struct StageTimes {
  double pyramid_ms = 0, sparse_alignment_ms = 0, reprojection_ms = 0, optimization_ms = 0,
         keyframe_ms = 0;
};

struct FrameReport {
  int frame_id = 0;
  Stage stage = Stage::FirstFrame;  // the stage the frame was processed in
  FrameResult result = FrameResult::Failure;
  geometry::SE3 T_world_cam;
  // Features the frame's sparse alignment kept (after a recovery from the closest keyframe: that
  // alignment's, which decided it).
  int sparse_alignment_features = 0;
  int reprojected_matches = 0;      // after pose optimisation removed the outliers
  int outliers = 0;
  int new_points = 0;               // points created from the depth prior
  // How it recovered from Relocalizing in this frame, if it did: SVO's alignment to the closest
  // keyframe, or CNN-SVO's new points on the last frame from its depth prior.
  enum class Recovery { None, ClosestKeyframe, DepthPrior } recovery = Recovery::None;
  bool relocalized() const { return recovery != Recovery::None; }
  std::string failure;              // why, when result == Failure
  // The first map was given up on this frame and started again from it (too few points still in
  // view, a failed second view): the keyframes before it are gone from the map.
  bool initialisation_restarted = false;
  StageTimes times;
};

// The depth prior of a frame: CV_32FC1 z-depth [m] of the camera's size (non-finite or <= 0:
// unknown), or an empty Mat when there is none for this frame.
using DepthSource = std::function<cv::Mat(const map::Frame& frame)>;

// How the first map is made: from the first frame's depth prior (CNN-SVO), or by SVO's KLT
// tracking and homography between two views (no depth needed; the map's scale is arbitrary).
enum class Initialisation { DepthPrior, KltHomography };
// "depth", "klt"; InputError otherwise.
Initialisation parseInitialisation(const std::string& name);

struct FrameHandlerOptions {
  config::VoParameters parameters;
  Initialisation initialisation = Initialisation::DepthPrior;
  // New keyframes get points from the depth source (features in free cells), instead of from
  // the depth filter: tracking judged alone.
  bool tracking_only = false;
  // SVO / CNN-SVO: at least 100 features with points; and at least init_min_tracked, which the
  // second frame must keep in view.
  int first_frame_min_features = 100;
  // New features per detection (first frame, depth-prior recovery, tracking-only keyframes, the
  // KLT start): the 200 strongest cell winners (CNN-SVO's max_fts; fixed, not taken from the
  // parameter set, so also 200 with --params svo). SVO's FastDetector and CNN-SVO's
  // detectFeatures2 keep every free cell's winner (about 500 on a KITTI frame); without the cap
  // the 13 rendered drives track as well (noise-level differences), but the weaker corners
  // double the sparse alignment's error at room depths and a depth-prior recovery fails in the
  // tests' scenes (docs/BENCHMARKS.md, twenty-second session).
  int detector_max_features = 200;
  int relocalization_min_tracked = 30; // SVO: sparse alignment must keep more than 30
  int pose_min_observations = 20;      // pose optimisation must keep at least 20
};

// The features the first frame needs: first_frame_min_features, and no fewer than the second
// frame must keep in view (init_min_tracked).
int firstFrameMinFeatures(const FrameHandlerOptions& options);
// InputError naming grid_size when a width x height image's grid has fewer cells than the first
// map needs features (one per cell: every frame would be lost). The constructor checks it;
// a program can before it renders or reads anything.
void requireGridForTheFirstMap(int width, int height, const FrameHandlerOptions& options);

class FrameHandler {
 public:
  FrameHandler(std::shared_ptr<const geometry::PinholeCamera> camera, FrameHandlerOptions options,
               DepthSource depth);

  // Processes the next image (CV_8UC1 of the camera's size).
  FrameReport addImage(const cv::Mat& image, double timestamp);

  Stage stage() const { return stage_; }
  const map::Map& map() const { return map_; }
  map::Map& map() { return map_; }
  std::shared_ptr<const map::Frame> lastFrame() const { return last_frame_; }
  const FrameHandlerOptions& options() const { return options_; }

  // Called with every new keyframe after it joined the map (the mapping side seeds it), and
  // with every other tracked frame (the mapping side updates its seeds with it).
  std::function<void(const std::shared_ptr<map::Frame>&)> on_keyframe;
  std::function<void(const std::shared_ptr<map::Frame>&)> on_frame;

 private:
  FrameReport processFirstFrame(const std::shared_ptr<map::Frame>& frame);
  FrameReport processSecondFrame(const std::shared_ptr<map::Frame>& frame);
  SparseAlignmentResult alignFirstStep(const map::Frame& kf, const map::Frame& frame,
                                       const geometry::SE3& T_cur_kf_prior) const;
  // A new first keyframe from `frame` (the map is cleared).
  FrameReport restartInitialisation(const std::shared_ptr<map::Frame>& frame);
  // SVO's two stages: the first frame's features for KLT, then the homography's first map.
  FrameReport processFirstFrameKlt(const std::shared_ptr<map::Frame>& frame);
  FrameReport processSecondFrameKlt(const std::shared_ptr<map::Frame>& frame);
  geometry::SE3 posePrior() const;  // the next frame's pose before tracking
  FrameReport processFrame(const std::shared_ptr<map::Frame>& frame);
  FrameReport relocalize(const std::shared_ptr<map::Frame>& frame);
  // The common tracking steps after the pose prior: optional sparse alignment against `ref`,
  // reprojection, pose and structure optimisation, quality and the keyframe decision.
  // `keyframe`: force the decision (initialisation) instead of the keyframe selection;
  // `keyframe_when_thin`: insufficient tracking quality (a sudden drop, or fewer than
  // quality_min_fts matches) makes a keyframe instead of a failure.
  FrameReport track(const std::shared_ptr<map::Frame>& frame, const geometry::SE3& T_prior,
                    const map::Frame* alignment_ref, std::optional<bool> keyframe = {},
                    bool keyframe_when_thin = false);
  void makeKeyframe(const std::shared_ptr<map::Frame>& frame, FrameReport& report);
  // SVO's map size limit (max_n_kfs): past it, the keyframes farthest from `newest` go.
  void limitMapSize(const map::Frame& newest);
  // Features in the free cells of `frame` with points from its depth prior; returns how many.
  // With fewer than `min_points` corners in those cells it asks for no depth and adds none.
  // `corners_found`: how many corners it found there.
  int addPointsFromDepth(map::Frame& frame, int min_points = 0, int* corners_found = nullptr);
  // Points the first keyframe needs.
  int firstFrameMinFeatures() const;
  int removeOutliersAfterPoseOptimization(map::Frame& frame, FrameReport& report);
  bool needKeyframe(const map::Frame& frame, int matches) const;

  std::shared_ptr<const geometry::PinholeCamera> camera_;
  FrameHandlerOptions options_;
  DepthSource depth_;
  map::Map map_;
  Reprojector reprojector_;
  SparseImageAligner aligner_, relocalization_aligner_;
  ConstantVelocityModel motion_;
  Stage stage_ = Stage::FirstFrame;
  std::shared_ptr<map::Frame> last_frame_;
  std::shared_ptr<map::Frame> first_keyframe_;
  KltHomographyInit klt_init_;
  int last_matches_ = 0;
  bool use_sparse_alignment_ = true;
  // After a depth-prior recovery: the next keyframe holds the gauge too (Frame::holdsGauge).
  bool gauge_keyframe_pending_ = false;
  int next_frame_id_ = 0;
};

}  // namespace cnnsvo::tracking
