#include "cnnsvo/mapping/epipolar_matcher.hpp"

#include <Eigen/Dense>
#include <cmath>
#include <limits>

#include "cnnsvo/image/image_pyramid.hpp"
#include "cnnsvo/tracking/affine_warp.hpp"

namespace cnnsvo::mapping {

using geometry::Vec2;
using geometry::Vec3;

int zmssd8x8(const unsigned char* a, int a_stride, const unsigned char* b, int b_stride) {
  int sum_a = 0, sum_b = 0, sum_sq = 0;
  for (int y = 0; y < 8; ++y)
    for (int x = 0; x < 8; ++x) {
      const int va = a[y * a_stride + x], vb = b[y * b_stride + x];
      sum_a += va;
      sum_b += vb;
      sum_sq += (va - vb) * (va - vb);
    }
  const int d = sum_a - sum_b;
  return sum_sq - d * d / 64;
}

std::optional<double> depthFromTriangulation(const geometry::SE3& T_cur_ref, const Vec3& f_ref,
                                             const Vec3& f_cur) {
  // lambda_ref R f_ref + t = lambda_cur f_cur: [R f_ref, f_cur] [lambda_ref; -lambda_cur] = -t.
  Eigen::Matrix<double, 3, 2> A;
  A.col(0) = T_cur_ref.rotation() * f_ref;
  A.col(1) = f_cur;
  const Eigen::Matrix2d AtA = A.transpose() * A;
  if (AtA.determinant() < 1e-6) return std::nullopt;
  const Eigen::Vector2d lambda = -AtA.inverse() * A.transpose() * T_cur_ref.translation();
  // rpg_svo's fabs: a solution behind both cameras is kept at its distance. Moving forwards,
  // the rays to a far point near the focus of expansion diverge by less than the pixel's noise
  // (solutions 2-120 m behind in the matcher's test); refusing them cost 3 of 553 true matches
  // there and the CNN prior's lead in the rendered VO test, while the filter gives such a
  // measurement of one pixel's parallax little weight (inverseDepthTau; docs/BENCHMARKS.md,
  // seventeenth and nineteenth sessions).
  return std::abs(lambda(0));
}

namespace {

// Liang-Barsky: the part of the segment a-b inside the box [lo, hi]; empty where none is.
std::optional<std::pair<Vec2, Vec2>> clipToBox(const Vec2& a, const Vec2& b, const Vec2& lo, const Vec2& hi) {
  const Vec2 d = b - a;
  double t0 = 0, t1 = 1;
  for (int k = 0; k < 2; ++k) {
    // Entering and leaving through the low and the high side of axis k.
    const double p[2] = {-d(k), d(k)}, q[2] = {a(k) - lo(k), hi(k) - a(k)};
    for (int side = 0; side < 2; ++side) {
      if (p[side] == 0) {
        if (q[side] < 0) return std::nullopt;  // parallel to the side and outside it
        continue;
      }
      const double t = q[side] / p[side];
      if (p[side] < 0) t0 = std::max(t0, t);
      else t1 = std::min(t1, t);
    }
  }
  if (t0 > t1) return std::nullopt;
  return std::pair<Vec2, Vec2>(a + t0 * d, a + t1 * d);
}

// The image on the undistorted unit plane, as the box around its corners and edge midpoints
// (with barrel distortion a little more than the image: the scan skips what lies outside).
std::pair<Vec2, Vec2> unitPlaneImageBox(const geometry::PinholeCamera& cam) {
  const double w = cam.width() - 1, h = cam.height() - 1;
  Vec2 lo = Vec2::Constant(std::numeric_limits<double>::infinity()), hi = -lo;
  for (const Vec2& px : {Vec2(0, 0), Vec2(w / 2, 0), Vec2(w, 0), Vec2(w, h / 2), Vec2(w, h), Vec2(w / 2, h),
                         Vec2(0, h), Vec2(0, h / 2)}) {
    const Vec2 xy = cam.unprojectToUnitPlane(px);
    lo = lo.cwiseMin(xy);
    hi = hi.cwiseMax(xy);
  }
  return {lo, hi};
}

// The unit-plane ends of the epipolar segment: the reference ray's points at depth_min (first)
// and depth_max (second) seen from the current camera, clipped to the image. An end behind the
// camera (it has driven past a wide prior's near end), or just in front of it, is first cut
// where the ray crosses a plane at a thousandth of the estimate's z (`z_estimate`, in the
// current camera): projected as it is, an end behind would land on the far side of the epipole
// (SVO projects it so). The part off the image cannot match; left in, it would count towards
// the step cap (an end just in front lies far off the image).
std::optional<std::pair<Vec2, Vec2>> epipolarSegment(const geometry::PinholeCamera& cam,
                                                     const geometry::SE3& T_cur_ref, const Vec3& bearing_ref,
                                                     double depth_min, double depth_max, double z_estimate) {
  const Vec3 origin = T_cur_ref.translation(), dir = T_cur_ref.rotation() * bearing_ref;
  const Vec3 p_a = origin + depth_min * dir, p_b = origin + depth_max * dir;
  const double z_near = 1e-3 * z_estimate;
  const auto unitPlane = [](const Vec3& p) { return Vec2(p.head<2>() / p.z()); };
  if (p_a.z() < z_near && p_b.z() < z_near) return std::nullopt;  // z is linear in depth: all too near
  const auto cut = [&] { return Vec3(origin + ((z_near - origin.z()) / dir.z()) * dir); };
  const auto [lo, hi] = unitPlaneImageBox(cam);
  return clipToBox(unitPlane(p_a.z() >= z_near ? p_a : cut()), unitPlane(p_b.z() >= z_near ? p_b : cut()), lo, hi);
}

}  // namespace

EpipolarSearch findEpipolarMatchDirect(const map::Frame& ref, const map::Frame& cur, const Vec2& px_ref,
                                       const Vec3& bearing_ref, int level_ref, double depth_estimate,
                                       double depth_min, double depth_max,
                                       const EpipolarMatcherOptions& options) {
  const EpipolarSearch not_searched{std::nullopt, EpipolarFailure::NotSearched};
  const EpipolarSearch no_match{std::nullopt, EpipolarFailure::NoMatch};
  const geometry::SE3 T_cur_ref = cur.T_cam_world() * ref.T_world_cam();
  // The patch is warped to the estimate's place: none where that lies behind the camera.
  const double z_estimate = (T_cur_ref * (bearing_ref * depth_estimate)).z();
  if (!(z_estimate > 0)) return not_searched;
  const auto& cam = cur.camera();
  const auto segment = epipolarSegment(cam, T_cur_ref, bearing_ref, depth_min, depth_max, z_estimate);
  if (!segment) return not_searched;
  const auto [uv_a, uv_b] = *segment;  // unit plane
  const Vec2 px_a = cam.projectUnitPlane(uv_a), px_b = cam.projectUnitPlane(uv_b);

  const Eigen::Matrix2d A = tracking::affineWarp(ref.camera(), cam, px_ref, bearing_ref,
                                                 depth_estimate, T_cur_ref, level_ref);
  const int level = tracking::bestSearchLevel(A, level_ref, std::min(options.max_search_level, cur.pyramid().size() - 1));
  const double scale = 1.0 / double(1 << level);
  EpipolarMatch match;
  match.search_level = level;
  match.epi_length_px = (px_a - px_b).norm() * scale;

  tracking::WarpedPatch patch;
  if (!tracking::warpPatch(ref.image(level_ref), A, px_ref, level_ref, level, patch)) return not_searched;

  const cv::Mat& img = cur.image(level);
  // Where an 8x8 patch (and align2D's border) fits at the search level: elsewhere nothing is
  // compared, so the frame says nothing about the seed.
  const auto patchFits = [&](const Vec2& pl) {
    const Eigen::Vector2i pi(int(std::lround(pl.x())), int(std::lround(pl.y())));
    return pi.x() >= tracking::kAlignPatchHalf + 1 && pi.y() >= tracking::kAlignPatchHalf + 1 &&
           pi.x() < img.cols - tracking::kAlignPatchHalf - 1 && pi.y() < img.rows - tracking::kAlignPatchHalf - 1;
  };
  Vec2 px_level = Vec2::Zero();
  if (match.epi_length_px < options.max_epi_length_optim) {
    // Short segment: align directly from its midpoint.
    px_level = image::levelFromBase(Vec2(0.5 * (px_a + px_b)), level);
    if (!patchFits(px_level)) return not_searched;
  } else {
    // Compared before the conversion: an end point just in front of the camera makes the
    // segment longer than an int can count.
    if (!(match.epi_length_px / options.step_px <= options.max_epi_search_steps)) return not_searched;
    const int n_steps = int(match.epi_length_px / options.step_px);
    // The 8x8 reference patch as bytes for the integer ZMSSD.
    unsigned char ref_patch[64];
    for (int y = 0; y < 8; ++y)
      for (int x = 0; x < 8; ++x)
        ref_patch[y * 8 + x] = static_cast<unsigned char>(std::clamp(std::lround(patch.at(x, y)), 0L, 255L));
    // n_steps + 1 positions from the far end to the near end, both scored (SVO starts a step
    // before the far end and stops a step short of the near one).
    const Vec2 step = (uv_a - uv_b) / double(n_steps);
    Vec2 uv = uv_b;
    Eigen::Vector2i last(-1, -1);
    int best = std::numeric_limits<int>::max();
    Vec2 best_px = Vec2::Zero();
    for (int i = 0; i <= n_steps; ++i, uv += step) {
      const Vec2 px0 = cam.project(Vec3(uv.x(), uv.y(), 1.0));
      const Vec2 pl = image::levelFromBase(px0, level);
      const Eigen::Vector2i pi(int(std::lround(pl.x())), int(std::lround(pl.y())));
      if (pi == last) continue;
      last = pi;
      if (!patchFits(pl)) continue;
      ++match.steps;
      const unsigned char* cur_patch = img.ptr<unsigned char>(pi.y() - tracking::kAlignPatchHalf) +
                                       (pi.x() - tracking::kAlignPatchHalf);
      const int score = zmssd8x8(ref_patch, 8, cur_patch, int(img.step[0]));
      if (score < best) {
        best = score;
        best_px = pl;  // align2D starts on the line, not at the scored pixel (as SVO)
      }
    }
    if (match.steps == 0) return not_searched;  // the whole segment in the border band
    if (best >= options.max_zmssd) return no_match;
    px_level = best_px;
  }
  if (!tracking::align2D(img, patch, px_level, options.alignment)) return no_match;
  match.px_cur = image::baseFromLevel(px_level, level);
  const auto depth = depthFromTriangulation(T_cur_ref, bearing_ref, cam.unproject(match.px_cur));
  if (!depth) return not_searched;  // rays too nearly parallel: no depth, not an outlier
  match.depth = *depth;
  return {match, EpipolarFailure::None};
}

}  // namespace cnnsvo::mapping
