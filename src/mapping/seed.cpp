#include "cnnsvo/mapping/seed.hpp"

#include <algorithm>
#include <cmath>
#include <limits>

namespace cnnsvo::mapping {

double Seed::sigma() const { return std::sqrt(sigma2); }
double Seed::searchMinDepth() const { return 1.0 / (mu + sigma()); }
double Seed::searchMaxDepth() const { return 1.0 / std::max(mu - sigma(), 1e-8); }

SeedPrior svoPrior(double scene_depth_median, double scene_depth_min) {
  const double z_range = 1.0 / scene_depth_min;
  return {1.0 / scene_depth_median, z_range * z_range / 36.0, z_range};
}

SeedPrior cnnPrior(double depth_along_bearing, double scene_depth_min) {
  const double s = 1.0 / (6.0 * depth_along_bearing);
  return {1.0 / depth_along_bearing, s * s, 1.0 / scene_depth_min};
}

double pixelErrorAngle(double focal_px) { return 2.0 * std::atan(1.0 / (2.0 * focal_px)); }

namespace {

// The triangle of the two camera centres and the point f z (reference frame) with the current
// ray turned by `angle` away from the baseline, as rpg_svo's computeTau: the baseline's length,
// beta+ at the current centre (between the turned ray and the baseline back to the reference)
// and gamma+ = pi - alpha - beta+ where the turned ray meets the reference ray (alpha, at the
// reference centre between f and t, does not turn).
struct TurnedTriangle {
  double baseline, beta_plus, gamma_plus;
};

TurnedTriangle turnedTriangle(const geometry::SE3& T_ref_cur, const geometry::Vec3& f, double z, double angle) {
  const geometry::Vec3 t = T_ref_cur.translation();
  const geometry::Vec3 a = f * z - t;
  const double t_norm = t.norm(), a_norm = a.norm();
  const double alpha = std::acos(std::clamp(f.dot(t) / t_norm, -1.0, 1.0));
  const double beta = std::acos(std::clamp(a.dot(-t) / (t_norm * a_norm), -1.0, 1.0));
  const double beta_plus = beta + angle;
  return {t_norm, beta_plus, M_PI - alpha - beta_plus};
}

}  // namespace

double computeTau(const geometry::SE3& T_ref_cur, const geometry::Vec3& f, double z,
                  double px_error_angle) {
  const TurnedTriangle tri = turnedTriangle(T_ref_cur, f, z, px_error_angle);
  const double z_plus = tri.baseline * std::sin(tri.beta_plus) / std::sin(tri.gamma_plus);
  return z_plus - z;
}

double inverseDepthTau(const geometry::SE3& T_ref_cur, const geometry::Vec3& f, double z,
                       double px_error_angle) {
  const TurnedTriangle tri = turnedTriangle(T_ref_cur, f, z, px_error_angle);
  // The law of sines for 1 / z+: finite and continuous where z+ passes infinity (gamma+
  // crosses 0 and turns negative: the turned ray meets the reference ray behind the camera).
  const double sin_beta_plus = std::sin(tri.beta_plus);
  if (!(sin_beta_plus > 0)) return std::numeric_limits<double>::infinity();  // turned past the baseline
  const double inv_z_plus = std::sin(tri.gamma_plus) / (tri.baseline * sin_beta_plus);
  return std::abs(1.0 / z - inv_z_plus);
}

SeedUpdate updateSeed(Seed& seed, double x, double tau2) {
  const double norm_scale = std::sqrt(seed.sigma2 + tau2);
  if (!std::isfinite(norm_scale)) return {};
  const double s2 = 1.0 / (1.0 / seed.sigma2 + 1.0 / tau2);
  const double m = s2 * (seed.mu / seed.sigma2 + x / tau2);
  const double d = (x - seed.mu) / norm_scale;
  double c1 = seed.a / (seed.a + seed.b) * std::exp(-0.5 * d * d) / (norm_scale * std::sqrt(2 * M_PI));
  double c2 = seed.b / (seed.a + seed.b) / seed.z_range;
  const double norm = c1 + c2;
  c1 /= norm;
  c2 /= norm;
  const double ab = seed.a + seed.b;
  const double f = c1 * (seed.a + 1) / (ab + 1) + c2 * seed.a / (ab + 1);
  const double e = c1 * (seed.a + 1) * (seed.a + 2) / ((ab + 1) * (ab + 2)) +
                   c2 * seed.a * (seed.a + 1) / ((ab + 1) * (ab + 2));
  const double mu_new = c1 * m + c2 * seed.mu;
  const double sigma2_new = c1 * (s2 + m * m) + c2 * (seed.sigma2 + seed.mu * seed.mu) - mu_new * mu_new;
  const double a_new = (e - f) / (f - e / f);
  const double b_new = a_new * (1 - f) / f;
  if (!std::isfinite(mu_new) || !std::isfinite(sigma2_new) || !(sigma2_new > 0) ||
      !std::isfinite(a_new) || !std::isfinite(b_new))
    return {};
  seed.mu = mu_new;
  seed.sigma2 = sigma2_new;
  seed.a = a_new;
  seed.b = b_new;
  ++seed.updates;
  return {true, c1};
}

bool converged(const Seed& seed, double threshold, bool relative) {
  return std::sqrt(seed.sigma2) < (relative ? seed.mu : seed.z_range) / threshold;
}

bool convergesWith(const Seed& seed, const SeedUpdate& update, double threshold, bool relative) {
  return update.applied && converged(seed, threshold, relative);
}

}  // namespace cnnsvo::mapping
