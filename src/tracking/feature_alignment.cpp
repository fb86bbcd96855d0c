#include "cnnsvo/tracking/feature_alignment.hpp"

#include <Eigen/Cholesky>

#include "cnnsvo/image/image_pyramid.hpp"

namespace cnnsvo::tracking {

namespace {
// Gauss-Newton over the parameters (motion along the `dof` basis vectors, intensity offset).
// The Jacobian of the patch with respect to the position is the reference patch's gradient
// (inverse compositional: computed once). Where that gradient is weaker than the current
// image's (a blur or scale change the warp did not take out), the full step overshoots by up to
// twice the distance to the minimum, and rpg_svo's undamped iteration can alternate between two
// positions on either side of it without ever converging. With halve_reversing_steps a step
// that reverses the previous one is halved, which lands such a two-cycle on its midpoint. The
// epipolar matcher takes it; the tracker keeps rpg_svo's iteration, whose non-convergence drops
// doubtful reprojection matches (damped, the tracking-only and full-VO runs got no better).
template <int Dof>
bool alignPatch(const cv::Mat& image, const WarpedPatch& patch,
                const Eigen::Matrix<double, 2, Dof>& basis, geometry::Vec2& px,
                const AlignmentOptions& options) {
  using Vec = Eigen::Matrix<double, Dof + 1, 1>;
  using Mat = Eigen::Matrix<double, Dof + 1, Dof + 1>;
  Vec jacobian[kAlignPatchSize * kAlignPatchSize];
  Mat H = Mat::Zero();
  for (int y = 0; y < kAlignPatchSize; ++y)
    for (int x = 0; x < kAlignPatchSize; ++x) {
      const geometry::Vec2 g(0.5 * (patch.at(x + 1, y) - patch.at(x - 1, y)),
                             0.5 * (patch.at(x, y + 1) - patch.at(x, y - 1)));
      Vec& J = jacobian[y * kAlignPatchSize + x];
      J.template head<Dof>() = basis.transpose() * g;
      J(Dof) = 1.0;  // intensity offset
      H += J * J.transpose();
    }
  const auto H_ldlt = H.ldlt();
  // A patch without texture in some direction (flat, or one straight edge) has a singular H:
  // rpg_svo's inverse is then not finite and the match refused, where the LDLT would solve
  // quietly with no motion along that direction and report convergence.
  const auto pivots = H_ldlt.vectorD();
  if (H_ldlt.info() != Eigen::Success || !(pivots.minCoeff() > 1e-9 * pivots.maxCoeff())) return false;
  double offset = 0.0;  // current image minus patch, estimated
  geometry::Vec2 estimate = px;
  geometry::Vec2 last_step = geometry::Vec2::Zero();  // the previous position update
  for (int iter = 0; iter < options.max_iterations; ++iter) {
    const double x0 = estimate.x() - kAlignPatchHalf, y0 = estimate.y() - kAlignPatchHalf;
    if (!image::canInterpolate(image, x0, y0, 1) ||
        !image::canInterpolate(image, x0 + kAlignPatchSize - 1, y0 + kAlignPatchSize - 1, 1))
      return false;
    // Bicubic: bilinear sampling blurs between pixel centres and biases the sub-pixel
    // position by up to 0.1 px on smooth texture.
    float current[kAlignPatchSize * kAlignPatchSize];
    image::interpolateCubicGrid(image, x0, y0, kAlignPatchSize, kAlignPatchSize, current);
    Vec b = Vec::Zero();
    for (int y = 0; y < kAlignPatchSize; ++y)
      for (int x = 0; x < kAlignPatchSize; ++x) {
        const double r = current[y * kAlignPatchSize + x] - patch.at(x, y) - offset;
        b += jacobian[y * kAlignPatchSize + x] * r;
      }
    Vec delta = H_ldlt.solve(b);
    if (!delta.allFinite()) return false;
    if (options.halve_reversing_steps && (basis * delta.template head<Dof>()).dot(last_step) < 0)
      delta *= 0.5;
    // r + J theta = 0 linearises I(px + d) - P - offset with the patch gradient standing in for
    // the image's (inverse compositional): theta = -H^-1 J^T r = -delta, i.e. the position
    // moves by -delta and the offset, which enters r with a minus sign, by +delta.
    const geometry::Vec2 step = basis * delta.template head<Dof>();
    last_step = step;
    estimate -= step;
    offset += delta(Dof);
    if (step.squaredNorm() < options.min_update_px * options.min_update_px) {
      px = estimate;
      return true;
    }
  }
  return false;
}
}  // namespace

bool align2D(const cv::Mat& image, const WarpedPatch& patch, geometry::Vec2& px,
             const AlignmentOptions& options) {
  return alignPatch<2>(image, patch, Eigen::Matrix2d::Identity(), px, options);
}

bool align1D(const cv::Mat& image, const WarpedPatch& patch, const geometry::Vec2& direction,
             geometry::Vec2& px, const AlignmentOptions& options) {
  return alignPatch<1>(image, patch, direction.normalized(), px, options);
}

}  // namespace cnnsvo::tracking
