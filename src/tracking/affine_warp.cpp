#include "cnnsvo/tracking/affine_warp.hpp"

#include "cnnsvo/image/image_pyramid.hpp"

namespace cnnsvo::tracking {

using geometry::Vec2;
using geometry::Vec3;

Eigen::Matrix2d affineWarp(const geometry::PinholeCamera& cam_ref,
                           const geometry::PinholeCamera& cam_cur, const Vec2& px_ref,
                           const Vec3& bearing_ref, double depth_along_bearing,
                           const geometry::SE3& T_cur_ref, int level_ref) {
  const double step = double(kAlignPatchHalf + 1) * double(1 << level_ref);
  // The neighbours lie on the plane through the point parallel to the image: their bearings
  // scaled so that they have the point's z.
  const Vec3 xyz_ref = bearing_ref * depth_along_bearing;
  const auto onPlane = [&](const Vec2& px) -> Vec3 {  // a Vec3, not an expression of locals
    const Vec3 f = cam_ref.unproject(px);
    return f * (xyz_ref.z() / f.z());
  };
  const Vec3 xyz_du = onPlane(px_ref + Vec2(step, 0));
  const Vec3 xyz_dv = onPlane(px_ref + Vec2(0, step));
  const Vec2 px_cur = cam_cur.project(T_cur_ref * xyz_ref);
  Eigen::Matrix2d A;
  A.col(0) = (cam_cur.project(T_cur_ref * xyz_du) - px_cur) / step;
  A.col(1) = (cam_cur.project(T_cur_ref * xyz_dv) - px_cur) / step;
  return A;
}

int bestSearchLevel(const Eigen::Matrix2d& A_cur_ref, int level_ref, int max_level) {
  double area = A_cur_ref.determinant() * double(1 << (2 * level_ref));
  int level = 0;
  while (area > 3.0 && level < max_level) {
    ++level;
    area *= 0.25;
  }
  return level;
}

bool warpPatch(const cv::Mat& ref_level_image, const Eigen::Matrix2d& A_cur_ref,
               const Vec2& px_ref, int level_ref, int search_level, WarpedPatch& patch) {
  // A sample offset d (search-level pixels of the current image) is 2^search d level-0 pixels
  // there, A^-1 of that in level-0 reference pixels, and / 2^level_ref on the reference level.
  const Eigen::Matrix2d A_ref_cur = A_cur_ref.inverse() * double(1 << search_level);
  const Vec2 centre = image::levelFromBase(px_ref, level_ref);
  const double level_scale = 1.0 / double(1 << level_ref);
  const int half = kAlignPatchHalf + 1;
  for (int y = 0; y < kAlignBorderedSize; ++y)
    for (int x = 0; x < kAlignBorderedSize; ++x) {
      // Bordered sample (x, y) is patch pixel (x - 1, y - 1), which align2D compares with the
      // image at px + (x - 1 - 4, y - 1 - 4): offsets -5..4 around the feature.
      const Vec2 d(x - half, y - half);
      const Vec2 p = centre + level_scale * (A_ref_cur * d);
      if (!image::canInterpolate(ref_level_image, p.x(), p.y(), 1)) return false;
      patch.bordered[y * kAlignBorderedSize + x] =
          image::interpolateCubic(ref_level_image, p.x(), p.y());
    }
  return true;
}

}  // namespace cnnsvo::tracking
