#include "cnnsvo/tracking/sparse_image_alignment.hpp"

#include <Eigen/Cholesky>
#include <cmath>
#include <limits>

namespace cnnsvo::tracking {
namespace {
using geometry::Mat3;
using geometry::SE3;
using geometry::Vec2;
using geometry::Vec3;
using geometry::Vec6;
using Mat6 = geometry::Mat6;

constexpr int kPatchHalf = 2;  // 4x4 patches, as SVO
constexpr int kPatchSize = 2 * kPatchHalf;
constexpr int kPatchArea = kPatchSize * kPatchSize;

// The reference side of one feature on one level: its 3-D point in the reference camera, the
// patch intensities and, per pixel, the Jacobian of the intensity with respect to the pose.
// With plane patches, also each pixel's own 3-D point on the feature's fronto-parallel plane.
struct ReferencePatch {
  Vec3 xyz_ref;
  Vec3 pixel_xyz_ref[kPatchArea];
  float intensity[kPatchArea];
  Eigen::Matrix<double, 6, 1> jacobian[kPatchArea];
};

// d(level pixel)/d(pose perturbation) of a point seen at xyz = scale * d(pixel)/d(point) *
// [I, -hat(xyz)].
Eigen::Matrix<double, 2, 6> levelPixelJacobian(const geometry::PinholeCamera& camera,
                                               const Vec3& xyz, double scale) {
  Eigen::Matrix<double, 3, 6> d_point_d_pose;
  d_point_d_pose << Mat3::Identity(), -geometry::hat(xyz);
  return scale * camera.projectJacobian(xyz) * d_point_d_pose;
}

std::vector<ReferencePatch> referencePatches(const map::Frame& ref, int level, bool plane_patches) {
  const cv::Mat& img = ref.image(level);
  const double scale = 1.0 / double(1 << level);
  std::vector<ReferencePatch> patches;
  for (const map::Feature& f : ref.features()) {
    // Not a deleted point (an outlier of BA or of the reprojection) nor a candidate: a
    // candidate's anchor (SVO adds that feature only when the candidate is promoted), or the
    // last frame's match to one. SVO aligns to those matches too; their points are fresh seeds,
    // with a CNN prior often at the network's depth error, and aligning to them tracked worse
    // (13 scenes, Sim3 ATE mean CNN 23.1 -> 26.1 mm, SVO 28.7 -> 32.4 mm; docs/BENCHMARKS.md,
    // twenty-ninth session).
    if (!f.observesMapPoint()) continue;
    const Vec2 centre = image::levelFromBase(f.px, level);
    const double x0 = centre.x() - kPatchHalf, y0 = centre.y() - kPatchHalf;
    // Gradients reach one pixel beyond the patch.
    if (!image::canInterpolate(img, x0 - 1, y0 - 1) ||
        !image::canInterpolate(img, x0 + kPatchSize, y0 + kPatchSize))
      continue;
    ReferencePatch p;
    // The map point where the map has it, with the appearance observed at the feature. SVO puts
    // the point on the feature's bearing instead (at the point's distance), and centring the
    // patch on the point's projection is the other consistent choice; over the 13 benchmark
    // drives both tracked worse alone (Sim3 ATE median 12.7 / 12.2 mm against 10.5 mm), with no
    // consistent difference in the full VO (docs/BENCHMARKS.md, ninth session).
    p.xyz_ref = ref.T_cam_world() * f.point->position_world;
    if (p.xyz_ref.z() <= 0) continue;
    const Eigen::Matrix<double, 2, 6> d_px_d_pose = levelPixelJacobian(ref.camera(), p.xyz_ref, scale);
    // The patch with a one-pixel border, sampled once: intensities and central differences.
    constexpr int kBordered = kPatchSize + 2;
    float g[kBordered * kBordered];
    image::interpolateGrid(img, x0 - 1, y0 - 1, kBordered, kBordered, g);
    for (int j = 0; j < kPatchSize; ++j)
      for (int i = 0; i < kPatchSize; ++i) {
        const int k = j * kPatchSize + i, c = (j + 1) * kBordered + (i + 1);
        p.intensity[k] = g[c];
        const double gx = 0.5 * (double(g[c + 1]) - double(g[c - 1]));
        const double gy = 0.5 * (double(g[c + kBordered]) - double(g[c - kBordered]));
        if (plane_patches) {
          const Vec2 xy = ref.camera().unprojectToUnitPlane(image::baseFromLevel(Vec2(x0 + i, y0 + j), level));
          p.pixel_xyz_ref[k] = Vec3(xy.x(), xy.y(), 1.0) * p.xyz_ref.z();
          const Eigen::Matrix<double, 2, 6> J = levelPixelJacobian(ref.camera(), p.pixel_xyz_ref[k], scale);
          p.jacobian[k] = (gx * J.row(0) + gy * J.row(1)).transpose();
        } else {
          p.jacobian[k] = (gx * d_px_d_pose.row(0) + gy * d_px_d_pose.row(1)).transpose();
        }
      }
    patches.push_back(p);
  }
  return patches;
}

struct NormalEquations {
  Mat6 H = Mat6::Zero();
  Vec6 b = Vec6::Zero();
  double chi2 = 0;
  int measurements = 0;
};

// Tukey's biweight for a residual scaled by 4.685 sigma (95 % efficiency for Gaussian noise).
double tukeyWeight(double r, double sigma) {
  const double u = r / (4.6851 * sigma);
  return std::abs(u) >= 1.0 ? 0.0 : (1.0 - u * u) * (1.0 - u * u);
}

// Tukey's loss, scaled to r^2 for small residuals and c^2 / 3 beyond c: the cost the weighted
// Gauss-Newton steps minimise, hence the one the rollback test compares. The weighted square
// w(r) r^2 is not: it peaks at 0.58 c and falls to 0 at c, so a step that brought residuals
// from there towards zero raised it and was rolled back (on the rendered 1 m step at frame 10
// the alignment stopped 23.4 mm from the truth instead of 10.8; docs/BENCHMARKS.md).
double tukeyLoss(double r, double sigma) {
  const double c = 4.6851 * sigma, u = r / c;
  if (std::abs(u) >= 1.0) return c * c / 3.0;
  const double v = 1.0 - u * u;
  return c * c / 3.0 * (1.0 - v * v * v);
}

// The current image at the patch moved rigidly with its feature's point: the reference shape.
bool sampleRigidPatch(const ReferencePatch& p, const map::Frame& cur, int level, const SE3& T_cur_ref,
                      float* out) {
  const cv::Mat& img = cur.image(level);
  const Vec3 xyz_cur = T_cur_ref * p.xyz_ref;
  if (xyz_cur.z() <= 0) return false;
  const Vec2 centre = image::levelFromBase(cur.camera().project(xyz_cur), level);
  const double x0 = centre.x() - kPatchHalf, y0 = centre.y() - kPatchHalf;
  if (!image::canInterpolate(img, x0, y0) ||
      !image::canInterpolate(img, x0 + kPatchSize - 1, y0 + kPatchSize - 1))
    return false;
  image::interpolateGrid(img, x0, y0, kPatchSize, kPatchSize, out);
  return true;
}

// The current image at each pixel's own plane point: the patch as the motion warps it.
bool samplePlanePatch(const ReferencePatch& p, const map::Frame& cur, int level, const SE3& T_cur_ref,
                      float* out) {
  const cv::Mat& img = cur.image(level);
  for (int k = 0; k < kPatchArea; ++k) {
    const Vec3 xyz_cur = T_cur_ref * p.pixel_xyz_ref[k];
    if (xyz_cur.z() <= 0) return false;
    const Vec2 px = image::levelFromBase(cur.camera().project(xyz_cur), level);
    if (!image::canInterpolate(img, px.x(), px.y())) return false;
    out[k] = image::interpolate(img, px.x(), px.y());
  }
  return true;
}

// Residuals I_cur(warp) - I_ref of every patch pixel at the estimate T_cur_ref, patch by patch
// (kPatchArea each); NaN for the pixels of a patch that projects behind the camera or outside
// the image.
std::vector<float> residualsAt(const std::vector<ReferencePatch>& patches, const map::Frame& cur,
                               int level, const SE3& T_cur_ref, bool plane_patches) {
  std::vector<float> residuals(patches.size() * kPatchArea, std::numeric_limits<float>::quiet_NaN());
  float sampled[kPatchArea];
  for (size_t n = 0; n < patches.size(); ++n) {
    const ReferencePatch& p = patches[n];
    const bool inside = plane_patches ? samplePlanePatch(p, cur, level, T_cur_ref, sampled)
                                      : sampleRigidPatch(p, cur, level, T_cur_ref, sampled);
    if (!inside) continue;
    float* r = &residuals[n * kPatchArea];
    for (int k = 0; k < kPatchArea; ++k) r[k] = sampled[k] - p.intensity[k];
  }
  return residuals;
}

// The residuals accumulated into G^T W G and G^T W r and their cost (W = 1 and squares, or
// Tukey weights and loss of scale `sigma` when it is positive).
NormalEquations accumulate(const std::vector<ReferencePatch>& patches,
                           const std::vector<float>& residuals, double sigma) {
  NormalEquations ne;
  for (size_t n = 0; n < patches.size(); ++n) {
    const float* rs = &residuals[n * kPatchArea];
    if (std::isnan(rs[0])) continue;  // the whole patch is out
    const ReferencePatch& p = patches[n];
    for (int k = 0; k < kPatchArea; ++k) {
      const double r = rs[k];
      const double w = sigma > 0 ? tukeyWeight(r, sigma) : 1.0;
      ne.H.noalias() += w * p.jacobian[k] * p.jacobian[k].transpose();
      ne.b.noalias() += w * p.jacobian[k] * r;
      ne.chi2 += sigma > 0 ? tukeyLoss(r, sigma) : r * r;
      ++ne.measurements;
    }
  }
  return ne;
}
// Robust scale of residuals: 1.4826 * median(|r|) over the valid ones (their median is ~0 at a
// good pose).
double madScale(const std::vector<float>& residuals) {
  std::vector<float> a;
  a.reserve(residuals.size());
  for (float v : residuals)
    if (!std::isnan(v)) a.push_back(std::abs(v));
  if (a.empty()) return 0.0;
  std::nth_element(a.begin(), a.begin() + long(a.size() / 2), a.end());
  return 1.4826 * double(a[a.size() / 2]);
}
// The unweighted photometric error at one pose: comparable between alignments of the same
// frames (the Tukey loss is not, its scale comes from each alignment's own starting residuals).
struct PlainError {
  int patches_inside = 0;
  double rms = 0;
};
PlainError plainErrorAt(const std::vector<ReferencePatch>& patches, const map::Frame& cur, int level,
                        const SE3& T_cur_ref, bool plane_patches) {
  const std::vector<float> residuals = residualsAt(patches, cur, level, T_cur_ref, plane_patches);
  PlainError e;
  double sum = 0;
  for (size_t n = 0; n < patches.size(); ++n) {
    const float* rs = &residuals[n * kPatchArea];
    if (std::isnan(rs[0])) continue;
    ++e.patches_inside;
    for (int k = 0; k < kPatchArea; ++k) sum += double(rs[k]) * rs[k];
  }
  if (e.patches_inside > 0) e.rms = std::sqrt(sum / (e.patches_inside * kPatchArea));
  return e;
}
}  // namespace

SparseAlignmentResult SparseImageAligner::align(const map::Frame& ref, const map::Frame& cur,
                                                const SE3& T_cur_ref_initial) const {
  SparseAlignmentResult result;
  result.T_cur_ref = T_cur_ref_initial;
  const int top = std::min({options_.max_level, ref.pyramid().size() - 1, cur.pyramid().size() - 1});
  for (int level = top; level >= options_.min_level; --level) {
    const std::vector<ReferencePatch> patches = referencePatches(ref, level, options_.plane_patches);
    if (patches.empty()) continue;
    SE3 T = result.T_cur_ref, T_before = T;
    double previous = std::numeric_limits<double>::infinity();
    bool converged = false;
    // The weights' scale is fixed per level from the residuals at its starting pose, so that
    // the robust cost of successive iterations stays comparable for the rollback test.
    double sigma = 0.0;
    for (int iter = 0; iter < options_.max_iterations; ++iter) {
      const std::vector<float> residuals = residualsAt(patches, cur, level, T, options_.plane_patches);
      if (iter == 0 && options_.robust_weights)
        sigma = std::max(madScale(residuals), 1.0);  // at least one grey level
      const NormalEquations ne = accumulate(patches, residuals, sigma);
      if (ne.measurements == 0) break;
      const double mean_chi2 = ne.chi2 / ne.measurements;
      if (mean_chi2 > previous) {  // the last step made it worse: undo it and stop
        T = T_before;
        converged = true;
        break;
      }
      previous = mean_chi2;
      const Vec6 delta = ne.H.ldlt().solve(ne.b);
      if (!delta.allFinite()) break;
      T_before = T;
      T = T * SE3::exp(-delta);  // inverse compositional update
      T = SE3(T.rotation().normalized(), T.translation());
      ++result.iterations;
      if (delta.cwiseAbs().maxCoeff() < options_.eps) {
        converged = true;
        break;
      }
    }
    result.T_cur_ref = T;
    if (level == options_.min_level) {
      const PlainError plain = plainErrorAt(patches, cur, level, T, options_.plane_patches);
      result.features_used = plain.patches_inside;
      result.final_rms = plain.rms;
      result.converged = converged;
    }
  }
  return result;
}

}  // namespace cnnsvo::tracking
