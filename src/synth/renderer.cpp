// Per frame: surfaces near enough are moved into the camera frame, clipped to the near plane,
// and binned by their projected bounding box into 16x16 pixel tiles, each tile's list sorted by
// the surfaces' nearest depth; a ray stops testing once the next surface cannot be closer.
// In the camera frame a ray through pixel (u, v) is d = ((u-cx)/fx, (v-cy)/fy, 1), so the ray
// parameter of a hit is its z-depth.
#include "cnnsvo/synth/renderer.hpp"

#include <algorithm>
#include <array>
#include <cmath>
#include <limits>

#include "cnnsvo/error.hpp"
#include "texture.hpp"

namespace cnnsvo::synth {

using geometry::Vec3;

namespace {
constexpr int kTile = 16;

struct CameraSurface {
  Vec3 origin, axis_s, axis_t, normal;
  Vec3 tex_s, tex_t;  // directions of the texture's s and t axes (world x and z for the ground)
  double length_s, length_t, normal_dot_origin, min_depth;
  float lighting;  // Lambert factor for a fixed sun, view independent
  const Surface* surface;
};

// Sun direction in world coordinates (y down): high, from the front right.
const Vec3 kSun = Vec3(0.4, -0.8, 0.45).normalized();

bool isGround(Material m) { return m == Material::Road || m == Material::Sidewalk; }

// Polygon clipped to z >= near; returns false when nothing is left.
bool clipAndBound(const std::array<Vec3, 4>& corners, double near,
                  const geometry::PinholeCamera& cam, double& min_depth, double bound[4]) {
  std::vector<Vec3> poly;
  for (size_t i = 0; i < 4; ++i) {
    const Vec3& a = corners[i];
    const Vec3& b = corners[(i + 1) % 4];
    if (a.z() >= near) poly.push_back(a);
    if ((a.z() >= near) != (b.z() >= near))
      poly.push_back(a + (near - a.z()) / (b.z() - a.z()) * (b - a));
  }
  if (poly.empty()) return false;
  min_depth = std::numeric_limits<double>::infinity();
  bound[0] = bound[1] = std::numeric_limits<double>::infinity();
  bound[2] = bound[3] = -std::numeric_limits<double>::infinity();
  for (const Vec3& p : poly) {
    min_depth = std::min(min_depth, p.z());
    const double u = cam.fx() * p.x() / p.z() + cam.cx(), v = cam.fy() * p.y() / p.z() + cam.cy();
    bound[0] = std::min(bound[0], u), bound[1] = std::min(bound[1], v);
    bound[2] = std::max(bound[2], u), bound[3] = std::max(bound[3], v);
  }
  return true;
}

class FrameCaster {
 public:
  FrameCaster(const StreetScene& scene, const geometry::PinholeCamera& cam,
              const geometry::SE3& T_world_cam, const RenderOptions& o)
      : cam_(cam), T_world_cam_(T_world_cam), o_(o) {
    tiles_x_ = (cam.width() + kTile - 1) / kTile;
    tiles_y_ = (cam.height() + kTile - 1) / kTile;
    tiles_.resize(size_t(tiles_x_) * size_t(tiles_y_));
    const geometry::SE3 T_cam_world = T_world_cam.inverse();
    const Vec3 eye = T_world_cam.translation();
    for (const Surface& s : scene.surfaces) {
      const Vec3 centre = s.origin + 0.5 * (s.length_s * s.axis_s + s.length_t * s.axis_t);
      const double radius = 0.5 * std::hypot(s.length_s, s.length_t);
      if ((centre - eye).norm() - radius > o.max_range_m) continue;
      CameraSurface c;
      c.origin = T_cam_world * s.origin;
      c.axis_s = T_cam_world.rotation() * s.axis_s;
      c.axis_t = T_cam_world.rotation() * s.axis_t;
      c.normal = c.axis_s.cross(c.axis_t);
      c.length_s = s.length_s;
      c.length_t = s.length_t;
      c.normal_dot_origin = c.normal.dot(c.origin);
      c.tex_s = isGround(s.material) ? Vec3(T_cam_world.rotation() * Vec3(1, 0, 0)) : c.axis_s;
      c.tex_t = isGround(s.material) ? Vec3(T_cam_world.rotation() * Vec3(0, 0, 1)) : c.axis_t;
      c.lighting = float(0.55 + 0.45 * std::abs(s.axis_s.cross(s.axis_t).dot(kSun)));
      c.surface = &s;
      const std::array<Vec3, 4> corners = {c.origin, c.origin + c.length_s * c.axis_s,
                                           c.origin + c.length_s * c.axis_s + c.length_t * c.axis_t,
                                           c.origin + c.length_t * c.axis_t};
      double bound[4];
      if (!clipAndBound(corners, o.near_m, cam, c.min_depth, bound)) continue;
      // A pixel's rays leave within half a pixel of its centre.
      const int tx0 = std::max(0, int(std::floor((std::max(bound[0], -1e7) - 1.0) / kTile)));
      const int ty0 = std::max(0, int(std::floor((std::max(bound[1], -1e7) - 1.0) / kTile)));
      const int tx1 =
          std::min(tiles_x_ - 1, int(std::floor((std::min(bound[2], 1e7) + 1.0) / kTile)));
      const int ty1 =
          std::min(tiles_y_ - 1, int(std::floor((std::min(bound[3], 1e7) + 1.0) / kTile)));
      if (tx0 > tx1 || ty0 > ty1) continue;
      const int index = int(surfaces_.size());
      surfaces_.push_back(c);
      for (int ty = ty0; ty <= ty1; ++ty)
        for (int tx = tx0; tx <= tx1; ++tx)
          tiles_[size_t(ty) * size_t(tiles_x_) + size_t(tx)].push_back(index);
    }
    for (auto& tile : tiles_)
      std::sort(tile.begin(), tile.end(), [&](int a, int b) {
        return surfaces_[size_t(a)].min_depth < surfaces_[size_t(b)].min_depth ||
               (surfaces_[size_t(a)].min_depth == surfaces_[size_t(b)].min_depth && a < b);
      });
  }

  // Nearest hit of the ray through (u, v) among the tile's surfaces: its depth, or +inf.
  double cast(double u, double v, const std::vector<int>& tile, const CameraSurface** hit,
              double* s_out, double* t_out) const {
    const Vec3 d((u - cam_.cx()) / cam_.fx(), (v - cam_.cy()) / cam_.fy(), 1.0);
    double best = std::numeric_limits<double>::infinity();
    for (int index : tile) {
      const CameraSurface& c = surfaces_[size_t(index)];
      if (c.min_depth >= best) break;
      const double denom = c.normal.dot(d);
      if (denom == 0) continue;
      const double t = c.normal_dot_origin / denom;
      if (!(t > o_.near_m && t < best)) continue;
      const Vec3 q = t * d - c.origin;
      const double s = q.dot(c.axis_s);
      if (s < 0 || s > c.length_s) continue;
      const double r = q.dot(c.axis_t);
      if (r < 0 || r > c.length_t) continue;
      best = t;
      *hit = &c;
      *s_out = s;
      *t_out = r;
    }
    return best;
  }

  // Sky at infinity: a function of the world direction only, brighter towards the zenith.
  float sky(double u, double v) const {
    const Vec3 w = (T_world_cam_.rotation() * ray(u, v)).normalized();
    return float(175.0 + 60.0 * std::clamp(-w.y(), 0.0, 1.0));
  }

  // Radiance of surface c seen along the ray through (u, v) (on c's plane, also a little past
  // its edges), its texture box-filtered over the pixel's footprint.
  float shade(double u, double v, const CameraSurface& c) const {
    const Vec3 d = ray(u, v);
    const double depth = c.normal_dot_origin / c.normal.dot(d);
    const Vec3 q = depth * d - c.origin;
    double s = q.dot(c.axis_s), t = q.dot(c.axis_t);
    const Surface& surface = *c.surface;
    if (isGround(surface.material)) {
      const Vec3 p = T_world_cam_ * Vec3(depth * d);
      s = p.x(), t = p.z();
    }
    return c.lighting *
           detail::albedo(surface.material, surface.texture_seed, s, t, footprint(c, d, depth));
  }

  // Extent along the texture axes of the surface area a pixel (times texture_filter_px) covers
  // around the hit of ray d at depth z. The hit is P = z d with z = (n.o) / (n.d), so moving the
  // pixel by one along u changes it by dP/du = z (d_u - d (n.d_u) / (n.d)), d_u = (1/fx, 0, 0)
  // (likewise v), i.e. distance / (focal |cos|) across the surface's tilt. The pixel's square
  // maps to a parallelogram whose extent along an axis a is |dP/du . a| + |dP/dv . a|.
  detail::Footprint footprint(const CameraSurface& c, const Vec3& d, double z) const {
    // dP/du . a = z / fx (a_x - (d . a) n_x / (n . d)), and likewise for v with y.
    const double ku = o_.texture_filter_px * z / cam_.fx(),
                 kv = o_.texture_filter_px * z / cam_.fy();
    const double nx = c.normal.x() / c.normal.dot(d), ny = c.normal.y() / c.normal.dot(d);
    const double ds = d.dot(c.tex_s), dt = d.dot(c.tex_t);
    return {std::abs(ku * (c.tex_s.x() - ds * nx)) + std::abs(kv * (c.tex_s.y() - ds * ny)),
            std::abs(ku * (c.tex_t.x() - dt * nx)) + std::abs(kv * (c.tex_t.y() - dt * ny))};
  }

  Vec3 ray(double u, double v) const {
    return Vec3((u - cam_.cx()) / cam_.fx(), (v - cam_.cy()) / cam_.fy(), 1.0);
  }

  const std::vector<int>& tile(int x, int y) const {
    return tiles_[size_t(y / kTile) * size_t(tiles_x_) + size_t(x / kTile)];
  }

 private:
  const geometry::PinholeCamera& cam_;
  geometry::SE3 T_world_cam_;
  RenderOptions o_;
  int tiles_x_ = 0, tiles_y_ = 0;
  std::vector<CameraSurface> surfaces_;
  std::vector<std::vector<int>> tiles_;
};
}  // namespace

RenderedView renderView(const StreetScene& scene, const geometry::PinholeCamera& camera,
                        const geometry::SE3& T_world_cam, const RenderOptions& options) {
  if (!camera.distortion().isZero())
    throw InputError("renderer", "camera distortion", "an undistorted pinhole camera");
  if (options.supersampling < 1 || options.supersampling > 8)
    throw InputError("renderer", "supersampling " + std::to_string(options.supersampling),
                     "1 to 8 rays per pixel side");
  const FrameCaster caster(scene, camera, T_world_cam, options);
  const int n = options.supersampling;
  const float weight = 1.0f / float(n * n);
  RenderedView view;
  view.radiance.create(camera.height(), camera.width(), CV_32FC1);
  view.depth.create(camera.height(), camera.width(), CV_32FC1);
  std::vector<const CameraSurface*> hits(size_t(n * n));
  for (int y = 0; y < camera.height(); ++y) {
    float* radiance = view.radiance.ptr<float>(y);
    float* depth = view.depth.ptr<float>(y);
    for (int x = 0; x < camera.width(); ++x) {
      const std::vector<int>& tile = caster.tile(x, y);
      const CameraSurface* centre = nullptr;
      double s, t;
      depth[x] = float(caster.cast(x, y, tile, &centre, &s, &t));
      // The n x n rays find what the pixel covers. The texture is box-filtered over the whole
      // pixel's footprint, so a surface covering the pixel is shaded once, at its centre; at
      // silhouettes each surface is shaded at the mean position of its rays, weighted by their
      // share, and the sky ray by ray.
      bool uniform = centre != nullptr;
      for (int j = 0; j < n; ++j)
        for (int i = 0; i < n; ++i) {
          const CameraSurface*& hit = hits[size_t(j * n + i)];
          hit = nullptr;
          caster.cast(x + (i + 0.5) / n - 0.5, y + (j + 0.5) / n - 0.5, tile, &hit, &s, &t);
          uniform = uniform && hit == centre;
        }
      if (uniform) {
        radiance[x] = caster.shade(x, y, *centre);
        continue;
      }
      float sum = 0;
      for (size_t k = 0; k < hits.size(); ++k) {
        const double u = x + (double(k % size_t(n)) + 0.5) / n - 0.5;
        const double v = y + (double(k / size_t(n)) + 0.5) / n - 0.5;
        if (!hits[k]) {
          sum += caster.sky(u, v) * weight;
          continue;
        }
        if (std::find(hits.begin(), hits.begin() + long(k), hits[k]) != hits.begin() + long(k))
          continue;  // this surface is done
        double su = 0, sv = 0;
        int count = 0;
        for (size_t m = k; m < hits.size(); ++m)
          if (hits[m] == hits[k]) {
            su += x + (double(m % size_t(n)) + 0.5) / n - 0.5;
            sv += y + (double(m / size_t(n)) + 0.5) / n - 0.5;
            ++count;
          }
        sum += caster.shade(su / count, sv / count, *hits[k]) * weight * float(count);
      }
      radiance[x] = sum;
    }
  }
  return view;
}

}  // namespace cnnsvo::synth
