#include "cnnsvo/tracking/matcher.hpp"

#include "cnnsvo/image/image_pyramid.hpp"
#include "cnnsvo/tracking/affine_warp.hpp"

namespace cnnsvo::tracking {

namespace {
// The reference patch (8x8 plus the 1-px border and one more pixel for the warp) must fit at
// the observation's level: SVO's border of halfpatch + 2.
constexpr int kReferenceBorder = kAlignPatchHalf + 2;
}  // namespace

std::optional<MatchResult> findMatchDirect(const map::MapPoint& point, const map::Frame& cur,
                                           const geometry::Vec2& px_predicted,
                                           const MatcherOptions& options) {
  const auto obs = point.closestViewObservation(cur.cameraCentreWorld());
  if (!obs) return std::nullopt;
  const map::Frame& ref = *obs->keyframe;
  const map::Feature& ref_ftr = ref.features()[size_t(obs->feature)];
  if (!ref.camera().isInFrame(ref_ftr.px, kReferenceBorder << ref_ftr.level, 0)) return std::nullopt;

  const geometry::SE3 T_cur_ref = cur.T_cam_world() * ref.T_world_cam();
  const double depth = (ref.cameraCentreWorld() - point.position_world).norm();
  const Eigen::Matrix2d A = affineWarp(ref.camera(), cur.camera(), ref_ftr.px, ref_ftr.bearing,
                                       depth, T_cur_ref, ref_ftr.level);
  // The level is chosen from the scale change alone (as if the reference patch were a level-0
  // patch): a coarse feature is aligned on the finest level its magnified patch allows. SVO's
  // level-aware choice (bestSearchLevel with the feature's level) matches coarse features on
  // their coarse level, and their level-0 precision then limits the pose: measured on the
  // 100-frame drive at 10 m/s, median translation error 20 mm with this choice, 51 mm with
  // SVO's (30 mm with SVO's level weights in pose optimisation; docs/BENCHMARKS.md).
  const int level = bestSearchLevel(A, 0, std::min(options.max_search_level, cur.pyramid().size() - 1));
  // Searched two or more levels below its own, a coarse feature's patch is magnified 4x or more:
  // a blur of a few coarse pixels that align2D cannot place (rendered drive, reference patch at
  // its own level: 2 of 27 level-2 and 0 of 39 level-3 features converged on level 0). It is
  // refused without aligning, which saves a third of the reprojection's alignments; taken from
  // the reference's level 0 instead, or searched one level below their own, such matches made
  // tracking less accurate (docs/BENCHMARKS.md, twelfth session).
  if (ref_ftr.level - level >= kRefusedMagnificationLevels) return std::nullopt;
  WarpedPatch patch;
  if (!warpPatch(ref.image(ref_ftr.level), A, ref_ftr.px, ref_ftr.level, level, patch))
    return std::nullopt;

  geometry::Vec2 px = image::levelFromBase(px_predicted, level);
  if (!align2D(cur.image(level), patch, px, options.alignment)) return std::nullopt;
  return MatchResult{image::baseFromLevel(px, level), level};
}

}  // namespace cnnsvo::tracking
