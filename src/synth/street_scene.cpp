// Street layout: the camera path is turned into an arc-length parametrised centre line with a
// local street frame (x right, y down, z along the path; the road plane at y = camera height),
// and objects are placed in those frames at random lateral offsets. A clearance check against
// every point of the path keeps objects off the road where the path bends back on itself.
#include "cnnsvo/synth/street_scene.hpp"

#include <algorithm>
#include <cmath>
#include <map>
#include <random>

#include "cnnsvo/error.hpp"

namespace cnnsvo::synth {

using geometry::Vec3;

namespace {

// Lateral layout [m] of the street cross-section, x right of the path.
constexpr double kRoadRight = 3.8;  // our lane [-1.7, 1.8], parking strip [1.8, 3.8]
constexpr double kRoadLeft = 7.0;   // opposite lane [-5.0, -1.7], parking strip [-7.0, -5.0]
constexpr double kKerbWidth = 0.25, kKerbHeight = 0.15;
constexpr double kGroundExtent = 45.0;  // sidewalk / ground reaches past the farthest facade
constexpr double kSegment = 2.0;        // road pieces along the path

struct StreetFrame {
  Vec3 origin, right, down, forward;
  Vec3 point(double x, double y, double z) const {
    return origin + x * right + y * down + z * forward;
  }
  Vec3 dir(double x, double y, double z) const { return x * right + y * down + z * forward; }
};

class CentreLine {
 public:
  explicit CentreLine(const geometry::SE3Vector& path, double behind, double ahead) {
    if (path.empty()) throw InputError("street scene", "path", "at least one camera pose");
    std::vector<Vec3> p;
    for (const auto& T : path)
      if (p.empty() || (T.translation() - p.back()).norm() > 1e-3) p.push_back(T.translation());
    // Directions at the ends: of the first / last motion, or where the camera looks.
    const auto level = [](Vec3 v) {
      v.y() = 0;
      return v.norm() > 1e-9 ? Vec3(v.normalized()) : Vec3(0, 0, 1);
    };
    const Vec3 first = p.size() > 1 ? Vec3((p[1] - p[0]).normalized())
                                    : level(path.front().rotation() * Vec3(0, 0, 1));
    const Vec3 last = p.size() > 1 ? Vec3((p.back() - p[p.size() - 2]).normalized())
                                   : level(path.back().rotation() * Vec3(0, 0, 1));
    points_.push_back(p.front() - behind * first);
    points_.insert(points_.end(), p.begin(), p.end());
    points_.push_back(p.back() + ahead * last);
    arc_.push_back(0);
    for (size_t i = 1; i < points_.size(); ++i)
      arc_.push_back(arc_.back() + (points_[i] - points_[i - 1]).norm());
  }

  double length() const { return arc_.back(); }

  Vec3 position(double s) const {
    s = std::clamp(s, 0.0, length());
    const size_t i = std::min<size_t>(
        size_t(std::upper_bound(arc_.begin(), arc_.end(), s) - arc_.begin()), arc_.size() - 1);
    const double seg = arc_[i] - arc_[i - 1];
    const double f = seg > 0 ? (s - arc_[i - 1]) / seg : 0.0;
    return points_[i - 1] + f * (points_[i] - points_[i - 1]);
  }

  // Frame with the forward axis smoothed over +-2 m (KITTI poses jitter at the cm level).
  StreetFrame frame(double s) const {
    Vec3 f = position(s + 2.0) - position(s - 2.0);
    if (f.norm() < 1e-9) f = Vec3(0, 0, 1);
    f.normalize();
    Vec3 right = Vec3(0, 1, 0).cross(f);  // world y is down (first camera's frame)
    if (right.norm() < 1e-6) right = Vec3(1, 0, 0);
    right.normalize();
    return {position(s), right, f.cross(right), f};
  }

 private:
  std::vector<Vec3> points_;
  std::vector<double> arc_;
};

// Every metre of the centre line, bucketed in a 16 m grid on world x-z for the clearance check.
class PathGrid {
 public:
  explicit PathGrid(const CentreLine& line) {
    for (double s = 0; s <= line.length(); s += 1.0) {
      const Vec3 p = line.position(s);
      cells_[key(p.x(), p.z())].push_back(p);
    }
  }
  // True when a path point lies in the local rectangle x in [x0, x1], z in [z0, z1] of `f`.
  bool blocked(const StreetFrame& f, double x0, double x1, double z0, double z1) const {
    double min_x = 1e300, max_x = -1e300, min_z = 1e300, max_z = -1e300;
    for (double x : {x0, x1})
      for (double z : {z0, z1}) {
        const Vec3 c = f.point(x, 0, z);
        min_x = std::min(min_x, c.x()), max_x = std::max(max_x, c.x());
        min_z = std::min(min_z, c.z()), max_z = std::max(max_z, c.z());
      }
    for (long cx = cell(min_x); cx <= cell(max_x); ++cx)
      for (long cz = cell(min_z); cz <= cell(max_z); ++cz) {
        const auto it = cells_.find({cx, cz});
        if (it == cells_.end()) continue;
        for (const Vec3& p : it->second) {
          const Vec3 d = p - f.origin;
          const double lx = d.dot(f.right), lz = d.dot(f.forward);
          if (lx >= x0 && lx <= x1 && lz >= z0 && lz <= z1 && std::abs(d.dot(f.down)) < 10.0)
            return true;
        }
      }
    return false;
  }

 private:
  static long cell(double v) { return static_cast<long>(std::floor(v / 16.0)); }
  static std::pair<long, long> key(double x, double z) { return {cell(x), cell(z)}; }
  std::map<std::pair<long, long>, std::vector<Vec3>> cells_;
};

class StreetBuilder {
 public:
  StreetBuilder(const geometry::SE3Vector& path, const SceneOptions& o)
      : o_(o), line_(path, o.behind_m, o.ahead_m), grid_(line_), rng_(o.seed) {}

  StreetScene build() {
    layRoad();
    for (int side : {+1, -1}) {
      layFacades(side);
      layParkedCars(side);
      layPolesAndTrees(side);
    }
    scene_.counts.surfaces = int(scene_.surfaces.size());
    return std::move(scene_);
  }

 private:
  // Explicit mapping of mt19937 output so the layout does not depend on the library's
  // distribution implementations.
  double uniform(double lo, double hi) { return lo + (hi - lo) * (double(rng_()) / 4294967296.0); }
  bool chance(double p) { return uniform(0, 1) < p; }

  void rect(const StreetFrame& f, Vec3 local_origin, Vec3 local_s, Vec3 local_t, double ls,
            double lt, Material m, std::uint32_t seed) {
    Surface s;
    s.origin = f.point(local_origin.x(), local_origin.y(), local_origin.z());
    s.axis_s = f.dir(local_s.x(), local_s.y(), local_s.z());
    s.axis_t = f.dir(local_t.x(), local_t.y(), local_t.z());
    s.length_s = ls;
    s.length_t = lt;
    s.material = m;
    s.texture_seed = seed;
    scene_.surfaces.push_back(s);
  }

  // Axis-aligned box in the street frame: x in [x0, x1], z in [z0, z1], from y_bottom up by
  // `height`. Vertical faces have t pointing up, so textures know the height above the bottom.
  void box(const StreetFrame& f, double x0, double x1, double z0, double z1, double y_bottom,
           double height, Material m, std::uint32_t seed, bool with_bottom) {
    const Vec3 ex(1, 0, 0), up(0, -1, 0), ez(0, 0, 1);
    rect(f, {x0, y_bottom, z0}, ex, up, x1 - x0, height, m, seed);
    rect(f, {x0, y_bottom, z1}, ex, up, x1 - x0, height, m, seed);
    rect(f, {x0, y_bottom, z0}, ez, up, z1 - z0, height, m, seed);
    rect(f, {x1, y_bottom, z0}, ez, up, z1 - z0, height, m, seed);
    rect(f, {x0, y_bottom - height, z0}, ez, ex, z1 - z0, x1 - x0, m, seed);
    if (with_bottom) rect(f, {x0, y_bottom, z0}, ez, ex, z1 - z0, x1 - x0, m, seed);
  }

  // Heading change [rad] over one segment towards `side` (+1 right, -1 left), around s; 0 when
  // the path bends the other way.
  double turnTowards(double s, int side) const {
    double turn = 0;
    for (double a : {s - kSegment, s}) {
      const StreetFrame f0 = line_.frame(a), f1 = line_.frame(a + kSegment);
      turn =
          std::max(turn, std::atan2(side * f1.forward.dot(f0.right), f1.forward.dot(f0.forward)));
    }
    return turn;
  }

  // Segments are rectangles along the local tangent: on the outside of a bend they fan apart, so
  // they overlap along the path by what the heading change opens at their far lateral edge; on
  // the inside they fan together and need no more than a small constant.
  double overlap(double s, int side, double lateral) const {
    return 0.3 + 1.2 * lateral * std::tan(std::min(turnTowards(s, -side), 1.0));
  }

  // On the inside of a bend, pieces reaching past the centre of curvature would fold over the
  // road beyond the bend; ground there is cut to 70 % of the turning radius.
  double insideLimit(double s, int side) const {
    const double turn = turnTowards(s, side);
    return turn > 1e-6 ? 0.7 * kSegment / turn : kGroundExtent;
  }

  void layRoad() {
    const double h = o_.camera_height_m, top = h - kKerbHeight;
    const Vec3 ex(1, 0, 0), up(0, -1, 0), ez(0, 0, 1);
    for (double s = 0; s < line_.length(); s += kSegment) {
      const StreetFrame f = line_.frame(s);
      ++scene_.counts.road_segments;
      const double ov = std::max(overlap(s, -1, kRoadLeft), overlap(s, +1, kRoadRight));
      rect(f, {-kRoadLeft, h, -ov}, ez, ex, kSegment + 2 * ov, kRoadLeft + kRoadRight,
           Material::Road, 0);
      for (double x : {1.8, -5.0})  // solid edge lines of the driving lanes
        rect(f, {x - 0.06, h - 0.005, 0}, ez, ex, kSegment + 0.02, 0.12, Material::Marking, 0);
      if (std::fmod(s, 10.0) < kSegment)  // dashed centre line: 3 m every 10 m
        rect(f, {-1.76, h - 0.005, 0}, ez, ex, 3.0, 0.12, Material::Marking, 0);
      for (int side : {+1, -1}) {
        const double edge = side > 0 ? kRoadRight : -kRoadLeft;
        const double kerb_x0 = side > 0 ? edge : edge - kKerbWidth;
        const double ov_k = overlap(s, side, std::abs(edge) + kKerbWidth);
        rect(f, {kerb_x0, top, -ov_k}, ez, ex, kSegment + 2 * ov_k, kKerbWidth, Material::Kerb, 1);
        rect(f, {edge, h, -ov_k}, ez, up, kSegment + 2 * ov_k, kKerbHeight, Material::Kerb, 2);
        // Sidewalk and the ground behind it, cut short where another part of the path passes.
        // Another stretch of road (8 m beyond the piece, so its far lane is clear too) may pass.
        const double inner = std::abs(edge) + kKerbWidth;
        double outer = std::max(inner + 1.0, std::min(kGroundExtent, insideLimit(s, side)));
        while (outer > inner + 1.0) {
          const double ov_w = overlap(s, side, outer);
          const double x0 = side > 0 ? inner + 2.5 : -outer - 8.0;
          const double x1 = side > 0 ? outer + 8.0 : -inner - 2.5;
          if (!grid_.blocked(f, x0, x1, -ov_w - 8.0, kSegment + ov_w + 8.0)) break;
          outer = inner + 0.5 * (outer - inner);
        }
        const double ov_w = overlap(s, side, outer);
        rect(f, {side > 0 ? inner : -outer, top, -ov_w}, ez, ex, kSegment + 2 * ov_w, outer - inner,
             Material::Sidewalk, 0);
      }
    }
  }

  // Local x range [x0, x1] of something at lateral distance `near` to `far` on `side`.
  static std::pair<double, double> span(int side, double near, double far) {
    return side > 0 ? std::pair{near, far} : std::pair{-far, -near};
  }

  void layFacades(int side) {
    const double h = o_.camera_height_m, top = h - kKerbHeight;
    const double min_setback = side > 0 ? 4.0 : 7.5;  // facades 4-40 m from the camera path
    double s = 0;
    while (s < line_.length()) {
      double length = uniform(8, 20);
      const double setback = chance(0.7) ? uniform(min_setback, 12) : uniform(12, 40);
      const double depth = uniform(8, 14), height = uniform(6, 20);
      const std::uint32_t seed = rng_();
      const StreetFrame f = line_.frame(s);
      const auto [x0, x1] = span(side, setback, setback + depth);
      // 2.5 m clear of our path on the road side, and a road width (8 m) clear of any other
      // stretch of it at the back and the ends; shorter blocks fit the inside of a bend.
      for (int attempt = 0; attempt < 3; ++attempt) {
        const double near_margin = side > 0 ? 2.5 : 8.0, far_margin = side > 0 ? 8.0 : 2.5;
        if (!grid_.blocked(f, x0 - near_margin, x1 + far_margin, -8.0, length + 8.0)) {
          box(f, x0, x1, 0, length, top, height, Material::Facade, seed, false);
          ++scene_.counts.facades;
          break;
        }
        if (length < 6) break;
        length *= 0.5;
      }
      s += length + (chance(0.3) ? uniform(2, 8) : 0.0);
    }
  }

  void layParkedCars(int side) {
    const double h = o_.camera_height_m;
    double s = uniform(0, 5);
    while (s < line_.length()) {
      if (!chance(0.55)) {
        s += uniform(2, 10);
        continue;
      }
      const double length = uniform(3.8, 4.8), width = uniform(1.7, 1.85),
                   height = uniform(1.4, 1.6);
      const double near = side > 0 ? 1.95 : 5.1;
      const auto [x0, x1] = span(side, near, near + width);
      const StreetFrame f = line_.frame(s);
      if (!grid_.blocked(f, x0 - 1.2, x1 + 1.2, -1.2, length + 1.2)) {
        const std::uint32_t seed = rng_();
        box(f, x0, x1, 0, length, h - 0.3, 0.7, Material::CarBody, seed, true);
        box(f, x0 + 0.1, x1 - 0.1, 0.9, length - 1.0, h - 1.0, height - 1.0, Material::CarCabin,
            seed, false);
        for (double zw : {0.45, length - 1.05})  // wheels, so the gap under the car is framed
          for (double xw : {x0 + 0.05, x1 - 0.3})
            box(f, xw, xw + 0.25, zw, zw + 0.6, h, 0.6, Material::Trunk, seed, false);
        ++scene_.counts.cars;
      }
      s += length + uniform(0.8, 3);
    }
  }

  void layPolesAndTrees(int side) {
    const double top = o_.camera_height_m - kKerbHeight;
    const double kerb_outer = (side > 0 ? kRoadRight : kRoadLeft) + kKerbWidth;
    for (double s = uniform(0, 10); s < line_.length(); s += uniform(18, 35)) {
      const StreetFrame f = line_.frame(s);
      const auto [x0, x1] = span(side, kerb_outer + 0.4, kerb_outer + 0.54);
      if (grid_.blocked(f, x0 - 1.5, x1 + 1.5, -1.5, 1.5)) continue;
      const double height = uniform(5, 7);  // drawn before the seed: argument order is unspecified
      const std::uint32_t seed = rng_();
      box(f, x0, x1, 0, 0.14, top, height, Material::Pole, seed, false);
      ++scene_.counts.poles;
    }
    for (double s = uniform(0, 10); s < line_.length(); s += uniform(10, 30)) {
      if (!chance(0.6)) continue;
      const StreetFrame f = line_.frame(s);
      const double crown = uniform(2.2, 3.2), crown_h = uniform(2.0, 3.5),
                   centre = kerb_outer + 1.8;
      const auto [cx0, cx1] = span(side, centre - 0.5 * crown, centre + 0.5 * crown);
      if (grid_.blocked(f, cx0 - 1.0, cx1 + 1.0, -1.0, crown + 1.0)) continue;
      const std::uint32_t seed = rng_();
      const auto [tx0, tx1] = span(side, centre - 0.15, centre + 0.15);
      const double zc = 0.5 * crown;
      box(f, tx0, tx1, zc - 0.15, zc + 0.15, top, 2.4, Material::Trunk, seed, false);
      box(f, cx0, cx1, 0, crown, top - 2.3, crown_h, Material::Leaves, seed, true);
      ++scene_.counts.trees;
    }
  }

  SceneOptions o_;
  CentreLine line_;
  PathGrid grid_;
  std::mt19937 rng_;
  StreetScene scene_;
};

}  // namespace

StreetScene buildStreetScene(const geometry::SE3Vector& path, const SceneOptions& options) {
  return StreetBuilder(path, options).build();
}

}  // namespace cnnsvo::synth
