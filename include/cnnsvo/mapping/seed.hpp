#pragma once
// A depth-filter seed (SVO section IV.D; Vogiatzis & Hernandez 2011; rpg_svo depth_filter.cpp,
// reference section 2.11): the inverse depth of one keyframe feature as a Gaussian x Beta
// posterior, N(mu, sigma^2) for the inlier depth and Beta(a, b) for the inlier ratio, over an
// inverse-depth range z_range whose uniform density models outlier measurements.
#include <optional>

#include "cnnsvo/geometry/se3.hpp"

namespace cnnsvo::mapping {

struct Seed {
  int id = 0;
  int keyframe_id = 0;     // the reference keyframe (whose feature this is)
  int feature = -1;        // index into that keyframe's features
  int batch_id = 0;        // keyframe counter when created (seeds die max_n_kfs later)
  geometry::Vec2 px = geometry::Vec2::Zero();          // level-0 pixel in the keyframe
  geometry::Vec3 bearing = geometry::Vec3::UnitZ();    // unit bearing in the keyframe
  int level = 0;
  double a = 10, b = 10;   // Beta: inlier / outlier pseudo-counts
  double mu = 0;           // mean inverse depth along the bearing [1/m]
  double sigma2 = 0;       // variance of the inverse depth
  double z_range = 0;      // inverse-depth range of the outlier density
  bool from_depth_prior = false;  // started from the network's depth (the CNN prior)
  int updates = 0;         // measurements fused (inliers and outliers)

  double sigma() const;
  // The depth interval the epipolar search covers: [1/(mu + sigma), 1/max(mu - sigma, 1e-8)].
  double searchMinDepth() const;
  double searchMaxDepth() const;
};

// The depth prior a seed starts from.
struct SeedPrior {
  double mu, sigma2, z_range;
};
// SVO: mu = 1/d_mean (the keyframe's median scene depth), z_range = 1/d_min, sigma2 =
// z_range^2 / 36, with d_min the value the frame handler passes (half the minimum scene depth).
SeedPrior svoPrior(double scene_depth_median, double scene_depth_min);
// CNN-SVO: mu = 1/d_cnn, sigma2 = 1/(6 d_cnn)^2; z_range = 1/d_min as SVO (the outlier range,
// and the convergence test where the filter holds CNN seeds to the absolute one). d_cnn is the
// predicted depth along the bearing.
SeedPrior cnnPrior(double depth_along_bearing, double scene_depth_min);

// The one-pixel angle 2 atan(1 / (2 f)) the measurement noise is derived from.
double pixelErrorAngle(double focal_px);

// Measurement uncertainty tau [m] of a depth z along the reference bearing f triangulated with
// the relative pose T_ref_cur (law of sines, rpg_svo computeTau): how much z grows when the
// current ray turns by px_error_angle. Where the rays meet at less than that angle z + tau is
// past infinity and tau is negative: use inverseDepthTau for the filter.
double computeTau(const geometry::SE3& T_ref_cur, const geometry::Vec3& f, double z,
                  double px_error_angle);

// The same one-pixel error in inverse depth, |1/z - 1/(z + tau)|: the measurement's standard
// deviation the depth filter fuses. rpg_svo converts tau as 0.5 (1/(z - tau) - 1/(z + tau)),
// equal to first order, which collapses towards 0 when the parallax is near one pixel (z + tau
// far past infinity on the negative side): driving forwards, far points near the focus of
// expansion were fused as nearly certain from a sub-pixel epipolar segment and converged 5-17 %
// off a perfect prior (docs/BENCHMARKS.md, nineteenth session). Here the inverse depth of the
// turned ray is computed directly, which stays finite through infinity; infinite (no weight)
// only where the turned ray passes the baseline.
double inverseDepthTau(const geometry::SE3& T_ref_cur, const geometry::Vec3& f, double z,
                       double px_error_angle);

struct SeedUpdate {
  bool applied = false;             // false: the update was not finite, the seed is unchanged
  double inlier_probability = 0;    // the mixture's weight of the measurement as an inlier (C1)
  explicit operator bool() const { return applied; }
};

// Fuses the inverse-depth measurement x with variance tau2 (the exact rpg_svo update, with the
// uniform outlier density 1/z_range).
SeedUpdate updateSeed(Seed& seed, double x, double tau2);

// Converged iff sqrt(sigma2) < z_range / threshold (CNN-SVO threshold 50, SVO 200). With
// `relative`, iff sqrt(sigma2) < mu / threshold instead: sigma / mu is the relative depth
// deviation, so near and far seeds are held to the same relative accuracy (not in SVO; the
// absolute test lets a far CNN seed pass at its first match, docs/BENCHMARKS.md).
bool converged(const Seed& seed, double threshold, bool relative = false);

// Whether `update` (just applied to `seed`) makes it converge: the test after an applied update
// (SVO tests after a refused one too). By sigma alone, as CNN-SVO: a far CNN seed that passes
// the absolute test at its prior converges at its first applied update, an outlier one too
// (which leaves sigma where it was). Requiring an inlier (C1 > 0.5) as well lost tracking in 5
// of 9 threaded runs on random-weight depth, against 0 of 9 (docs/BENCHMARKS.md, twenty-eighth
// session), and changed nothing on the simulated network.
bool convergesWith(const Seed& seed, const SeedUpdate& update, double threshold, bool relative = false);

}  // namespace cnnsvo::mapping
