#include "cnnsvo/synth/parametric_path.hpp"

#include <cmath>

#include "cnnsvo/error.hpp"

namespace cnnsvo::synth {

using geometry::SE3;
using geometry::SO3;
using geometry::Vec3;

PathKind parsePathKind(const std::string& name) {
  if (name == "straight") return PathKind::Straight;
  if (name == "curves") return PathKind::Curves;
  if (name == "stop-and-go") return PathKind::StopAndGo;
  throw InputError("--path", name, "straight, curves or stop-and-go");
}

namespace {
// Speed at time t: constant, or 12 s cycles of cruise, brake, stand, accelerate.
double speedAt(const PathOptions& o, double t) {
  if (o.kind != PathKind::StopAndGo) return o.speed_mps;
  const double phase = std::fmod(t, 12.0);
  if (phase < 5.0) return o.speed_mps;
  if (phase < 7.0) return o.speed_mps * (7.0 - phase) / 2.0;  // braking
  if (phase < 8.0) return 0.0;                                 // standing
  if (phase < 10.0) return o.speed_mps * (phase - 8.0) / 2.0;  // accelerating
  return o.speed_mps;
}

// Yaw rate [rad/s]: alternating bends of about 45 degrees for curves.
double yawRateAt(const PathOptions& o, double t) {
  if (o.kind != PathKind::Curves) return 0.0;
  return 0.12 * std::sin(2.0 * M_PI * t / 14.0);
}
}  // namespace

geometry::SE3Vector makeParametricPath(const PathOptions& o) {
  if (o.frames < 1) throw InputError("--frames", std::to_string(o.frames), "at least 1 frame");
  if (!(o.rate_hz > 0)) throw InputError("rate", std::to_string(o.rate_hz), "a positive rate");
  if (!(o.speed_mps >= 0 && o.speed_mps <= 100))
    throw InputError("--speed", std::to_string(o.speed_mps), "a speed from 0 to 100 m/s");
  const double dt = 1.0 / o.rate_hz;
  constexpr int kSubsteps = 20;  // integrate the heading finely between frames
  geometry::SE3Vector poses;
  poses.reserve(size_t(o.frames));
  double yaw = 0.0, x = 0.0, z = 0.0;
  for (int i = 0; i < o.frames; ++i) {
    const double t = i * dt;
    // Camera y points down, so a left turn (towards -x) is a negative rotation about y.
    const double pitch = 0.01 * std::sin(2.0 * M_PI * t / 3.0);
    const SO3 R = SO3::exp(Vec3(0, yaw, 0)) * SO3::exp(Vec3(pitch, 0, 0));
    const double bump = 0.02 * std::sin(2.0 * M_PI * t / 2.5) * o.camera_height_m / 1.65;
    poses.emplace_back(R, Vec3(x, bump, z));
    for (int s = 0; s < kSubsteps; ++s) {
      const double ts = t + (s + 0.5) * dt / kSubsteps;
      const double v = speedAt(o, ts);
      x += v * std::sin(yaw) * dt / kSubsteps;
      z += v * std::cos(yaw) * dt / kSubsteps;
      yaw += yawRateAt(o, ts) * dt / kSubsteps;
    }
  }
  return poses;
}

}  // namespace cnnsvo::synth
