#pragma once
// The affine warp between a reference view of a patch and the current view (rpg_svo
// matcher.cpp warp::), the pyramid level to search on, and the warped patch itself.
#include <opencv2/core.hpp>

#include "cnnsvo/geometry/pinhole_camera.hpp"
#include "cnnsvo/geometry/se3.hpp"
#include "cnnsvo/tracking/feature_alignment.hpp"

namespace cnnsvo::tracking {

// A_cur_ref: how a small pixel offset around the feature in the reference image (at
// `level_ref`) maps to a level-0 offset in the current image. From the feature's level-0
// pixel, its bearing and depth along it, and the relative pose; computed by projecting two
// neighbours (halfpatch + 1 level pixels to the right and below) through the 3-D point's plane
// parallel to the reference image.
Eigen::Matrix2d affineWarp(const geometry::PinholeCamera& cam_ref,
                           const geometry::PinholeCamera& cam_cur, const geometry::Vec2& px_ref,
                           const geometry::Vec3& bearing_ref, double depth_along_bearing,
                           const geometry::SE3& T_cur_ref, int level_ref);

// The level of the current pyramid on which the warped patch has about its reference size. The
// reference patch covers 8x8 pixels of level `level_ref`, i.e. 4^level_ref times the area A
// maps (A relates level-0 offsets): starting from area det(A) 4^level_ref, quarter it while it
// exceeds 3, up to max_level (SVO getBestSearchLevel on its level-scaled warp). A feature
// detected on level 3 and seen at the same scale is searched on level 3, not on level 0 where
// its patch would be magnified eightfold into a blur.
int bestSearchLevel(const Eigen::Matrix2d& A_cur_ref, int level_ref, int max_level);

// Samples the reference image (the pyramid level `level_ref` of it) around px_ref so that the
// result looks as the patch does on `search_level` of the current image. False when a sample
// falls outside the reference image.
bool warpPatch(const cv::Mat& ref_level_image, const Eigen::Matrix2d& A_cur_ref,
               const geometry::Vec2& px_ref, int level_ref, int search_level, WarpedPatch& patch);

}  // namespace cnnsvo::tracking
