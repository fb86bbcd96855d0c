#include "texture.hpp"

#include <algorithm>
#include <cmath>

namespace cnnsvo::synth::detail {

namespace {
std::uint32_t mix(std::uint32_t h) {
  // lowbias32 (Chris Wellons' integer hash constants): good avalanche, a few cycles.
  h ^= h >> 16;
  h *= 0x7feb352du;
  h ^= h >> 15;
  h *= 0x846ca68bu;
  h ^= h >> 16;
  return h;
}

// floor() without a library call (the baseline x86-64 target has no rounding instruction); for
// |v| < 2^63, which texture coordinates in metres are by far.
std::int64_t floorInt(double v) {
  const auto i = static_cast<std::int64_t>(v);
  return i - (double(i) > v);
}
double floorD(double v) { return double(floorInt(v)); }

float smooth(float f) { return f * f * (3.0f - 2.0f * f); }

double clamp01(double v) { return std::clamp(v, 0.0, 1.0); }
float lerp(float a, float b, double w) { return a + float(w) * (b - a); }

// ---- box filters over [x - w/2, x + w/2] (w > 0) ----

// Fraction of the window at or beyond `edge`: a step integrated over the window, a linear ramp.
// Widths come as their reciprocals (inv_w = 1 / w): these run several times per ray.
double stepCover(double x, double edge, double inv_w) { return clamp01((x - edge) * inv_w + 0.5); }

// Fraction of the window inside [lo, hi).
double bandCover(double x, double lo, double hi, double inv_w) {
  return stepCover(x, lo, inv_w) - stepCover(x, hi, inv_w);
}

// Fraction of the window inside the pulses [k * period, k * period + width), k integer: the
// difference of the pulse train's integral at the window's ends, exact for any window width.
double pulseCover(double x, double w, double inv_w, double period, double inv_period,
                  double width) {
  if (width <= 0) return 0;
  // Integral from the start of the period holding the window's start.
  const double k = floorD((x - 0.5 * w) * inv_period);
  const double a = x - 0.5 * w - k * period, b = a + w;
  if (b < period) return (std::min(b, width) - std::min(a, width)) * inv_w;  // within one period
  const double kb = floorD(b * inv_period);
  return (kb * width + std::min(b - kb * period, width) - std::min(a, width)) * inv_w;
}

// Length of [a0, a1) inside [b0, b1].
double overlap(double a0, double a1, double b0, double b1) {
  return std::max(0.0, std::min(a1, b1) - std::max(a0, b0));
}

// Weight of a detail of scale `scale` [m] under a footprint: 1 up to half the scale, fading
// linearly to 0 (the detail replaced by its mean) at a footprint of the whole scale.
double detailWeight(double footprint, double scale) {
  return clamp01(2.0 - 2.0 * footprint / scale);
}

// Lattice value noise in [0, 1): smooth, band-limited around one cycle per lattice unit.
float valueNoise(double x, double y, std::uint32_t seed) {
  const std::int64_t ix = floorInt(x), iy = floorInt(y);
  const float fx = smooth(static_cast<float>(x - double(ix)));
  const float fy = smooth(static_cast<float>(y - double(iy)));
  const float a = hashUnit(ix, iy, seed), b = hashUnit(ix + 1, iy, seed);
  const float c = hashUnit(ix, iy + 1, seed), d = hashUnit(ix + 1, iy + 1, seed);
  return (a + (b - a) * fx) * (1 - fy) + (c + (d - c) * fx) * fy;
}

// Value noise of `frequency` cycles per metre filtered for footprint `fp` [m]: an octave keeps
// its full contrast up to 4 footprints per cycle and fades to its mean (0.5) at 2, i.e.
// weight = clamp(2 - 4 fp f, 0, 1).
float filteredNoise(double x, double y, double frequency, std::uint32_t seed, double fp) {
  const double w = detailWeight(fp, 0.5 / frequency);
  if (w <= 0) return 0.5f;
  return 0.5f + float(w) * (valueNoise(x * frequency, y * frequency, seed) - 0.5f);
}

// Octaves of value noise in [0, 1), the finest first scale `frequency` cycles per metre, each
// filtered for footprint `fp` as above (octaves past the cut-off cost nothing).
float fbm(double x, double y, double frequency, int octaves, std::uint32_t seed, double fp) {
  float sum = 0, norm = 0, amplitude = 1;
  for (int o = 0; o < octaves; ++o) {
    const double w = detailWeight(fp, 0.5 / frequency);
    if (w > 0)
      sum += amplitude * float(w) *
             (valueNoise(x * frequency, y * frequency, seed + 977u * std::uint32_t(o)) - 0.5f);
    norm += amplitude;
    amplitude *= 0.5f;
    frequency *= 2.0;
  }
  return 0.5f + sum / norm;
}

// Filter widths: at least the physical width of an edge.
struct Widths {
  double s, t, inv_s, inv_t, noise;
  explicit Widths(Footprint f)
      : s(std::max(f.s, kMinEdgeWidth)),
        t(std::max(f.t, kMinEdgeWidth)),
        inv_s(1 / s),
        inv_t(1 / t),
        noise(std::max(f.s, f.t)) {}
};

// Cells of ps x pt [m] (rows along t; odd rows shifted by half a cell along s when staggered;
// pt <= 0: a single row), each starting with a joint js wide along s and jt along t, the cell
// faces shaded by hashUnit(cell, row, seed). Box-filtered over the window: the joint fraction, and
// the mean shade of the faces it covers, fading to 0.5 once the window spans a cell.
struct Masonry {
  double joint;
  float shade;
};

Masonry masonry(double s, double t, const Widths& w, double ps, double pt, double js, double jt,
                bool stagger, std::uint32_t seed) {
  const bool rows = pt > 0;
  const double inv_ps = 1 / ps, inv_pt = rows ? 1 / pt : 0.0;
  const double fade = detailWeight(std::max(w.s * inv_ps, w.t * inv_pt), 1.0);
  const double s0 = s - 0.5 * w.s, s1 = s + 0.5 * w.s, t0 = t - 0.5 * w.t, t1 = t + 0.5 * w.t;
  const std::int64_t r0 = floorInt(t0 * inv_pt), r1 = floorInt(t1 * inv_pt);
  if (fade > 0 && r0 == r1 && (!rows || t0 >= double(r0) * pt + jt)) {
    // Fast path, most lookups: the window lies inside one cell's face.
    const double shift = stagger && (r0 & 1) ? 0.5 * ps : 0.0;
    const std::int64_t c = floorInt((s0 + shift) * inv_ps);
    if (s0 + shift >= double(c) * ps + js && s1 + shift < double(c + 1) * ps)
      return {0.0, 0.5f + float(fade) * (hashUnit(c, r0, seed) - 0.5f)};
  }
  const double ht = rows ? pulseCover(t, w.t, w.inv_t, pt, inv_pt, jt) : 0.0;
  double vs = 0;
  if (rows && stagger) {
    // Fraction of the window in odd rows (shifted by half a cell): all or nothing in one row.
    const double odd =
        r0 == r1 ? double(r0 & 1) : pulseCover(t - pt, w.t, w.inv_t, 2 * pt, 0.5 * inv_pt, pt);
    if (odd < 1) vs += (1 - odd) * pulseCover(s, w.s, w.inv_s, ps, inv_ps, js);
    if (odd > 0) vs += odd * pulseCover(s + 0.5 * ps, w.s, w.inv_s, ps, inv_ps, js);
  } else {
    vs = pulseCover(s, w.s, w.inv_s, ps, inv_ps, js);
  }
  Masonry m{ht + (1 - ht) * vs, 0.5f};
  if (fade <= 0) return m;
  // The window is under a cell wide here, so it touches at most 2 x 2 cells.
  double sum = 0, area = 0;
  for (std::int64_t r = r0; r <= r1; ++r) {
    const double ot = rows ? overlap(double(r) * pt + jt, double(r + 1) * pt, t0, t1) : 1.0;
    if (ot <= 0) continue;
    const double shift = stagger && (r & 1) ? 0.5 * ps : 0.0;
    const double a = s0 + shift, b = s1 + shift;
    for (std::int64_t c = floorInt(a * inv_ps); c <= floorInt(b * inv_ps); ++c) {
      const double os = overlap(double(c) * ps + js, double(c + 1) * ps, a, b);
      if (os <= 0) continue;
      sum += hashUnit(c, r, seed) * ot * os;
      area += ot * os;
    }
  }
  if (area > 0) m.shade = 0.5f + float(fade * (sum / area - 0.5));
  return m;
}

// Asphalt: grain at 2-16 cm, tone at metres, and darker rectangular repair patches (corners).
float road(double x, double z, const Widths& w) {
  float v = 95.0f + 55.0f * (fbm(x, z, 6.0, 3, 11u, w.noise) - 0.5f) +
            30.0f * (filteredNoise(x, z, 0.4, 12u, w.noise) - 0.5f);
  // Patches lie at least 0.4 m inside their 4 m cell: while the window is under that, it sees
  // only this cell's patch; beyond, patches fade to their mean cover (35 % of cells, 18 % each).
  const double cell = 4.0, mean_cover = 0.35 * 0.4 * 0.45;
  const double fade = detailWeight(std::max(w.s, w.t), 0.4);
  double cover = 0;
  if (fade > 0) {
    const std::int64_t cx = floorInt(x / cell), cz = floorInt(z / cell);
    if (hashUnit(cx, cz, 13u) < 0.35f) {
      const double x0 = cell * (double(cx) + 0.1 + 0.3 * hashUnit(cx, cz, 14u));
      const double z0 = cell * (double(cz) + 0.1 + 0.3 * hashUnit(cx, cz, 15u));
      cover =
          bandCover(x, x0, x0 + 0.4 * cell, w.inv_s) * bandCover(z, z0, z0 + 0.45 * cell, w.inv_t);
    }
  }
  return v - 28.0f * float(fade * cover + (1 - fade) * mean_cover);
}

// Paving slabs of 60 cm with dark joints and per-slab shade.
float sidewalk(double x, double z, const Widths& w) {
  const Masonry m = masonry(x, z, w, 0.6, 0.6, 0.024, 0.024, false, 21u);
  const float face =
      125.0f + 50.0f * (m.shade - 0.5f) + 30.0f * (fbm(x, z, 5.0, 2, 22u, w.noise) - 0.5f);
  return lerp(face, 70.0f, m.joint);
}

// Kerb stones of 1 m with dark joints.
float kerb(double s, double t, const Widths& w) {
  const Masonry m = masonry(s, t, w, 1.0, 0.0, 0.03, 0.0, false, 31u);
  const float face =
      165.0f + 50.0f * (m.shade - 0.5f) + 25.0f * (fbm(s, t, 8.0, 2, 32u, w.noise) - 0.5f);
  return lerp(face, 60.0f, m.joint);
}

// Brick wall with a grid of windows (upper floors) and shop windows / doors (ground floor);
// each building draws its tone, window spacing and brick size from its seed. Windows lie well
// inside their cell of the grid, so the window covers of this cell are all a window sees.
float facade(std::uint32_t seed, double s, double t, const Widths& w) {
  const float base = 80.0f + 100.0f * hashUnit(0, 0, seed);
  const double spacing = 2.5 + 1.5 * hashUnit(1, 0, seed);
  const double floor_h = 3.0 + 0.6 * hashUnit(2, 0, seed);
  const std::int64_t column = floorInt(s / spacing), storey = floorInt(t / floor_h);
  const double u = s - double(column) * spacing, h = t - double(storey) * floor_h;
  const double win_w = 0.45 * spacing, u0 = 0.5 * (spacing - win_w);
  // Cover of the frame's outer rectangle, of the glass inside it and of the mullion, and what
  // the glass shows.
  double outer = 0, inner = 0, mullion = 0;
  float frame = 0, glass = 0;
  if (storey == 0) {
    const bool door = hashUnit(column, 7, seed) < 0.3f;
    const double top = door ? 2.2 : 2.4, bottom = door ? 0.0 : 0.7;
    outer = bandCover(u, u0 - 0.08, u0 + win_w + 0.08, w.inv_s) *
            bandCover(h, bottom - 0.08, top + 0.08, w.inv_t);
    if (outer > 0) {
      inner = bandCover(u, u0, u0 + win_w, w.inv_s) * bandCover(h, bottom, top, w.inv_t);
      frame = 210.0f;
      glass = door ? 45.0f + 20.0f * hashUnit(column, 8, seed)
                   : 35.0f + 50.0f * fbm(s, t, 1.5, 2, seed + 5u, w.noise);
    }
  } else if (hashUnit(column, storey, seed + 1u) > 0.08f) {  // a few bricked-up windows
    outer = bandCover(u, u0 - 0.07, u0 + win_w + 0.07, w.inv_s) * bandCover(h, 0.85, 2.45, w.inv_t);
    if (outer > 0) {
      const double glass_h = bandCover(h, 0.92, 2.38, w.inv_t);
      inner = bandCover(u, u0, u0 + win_w, w.inv_s) * glass_h;
      const double centre = u0 + 0.5 * win_w;
      mullion = bandCover(u, centre - 0.03, centre + 0.03, w.inv_s) * glass_h;
      frame = 215.0f;
      glass = 30.0f + 70.0f * fbm(s, t, 0.8, 2, seed + 6u, w.noise) +
              25.0f * hashUnit(column, storey, seed + 2u);
    }
  }
  float wall = 0;
  if (outer < 1) {
    // Bricks: 7.5 cm courses, 24 cm bricks offset every other course, light mortar.
    const double course = 0.075, brick = 0.24 + 0.06 * hashUnit(3, 0, seed);
    const Masonry m = masonry(s, t, w, brick, course, 0.012, 0.012, true, seed + 3u);
    const float face =
        base + 40.0f * (m.shade - 0.5f) + 30.0f * (fbm(s, t, 0.5, 2, seed + 4u, w.noise) - 0.5f);
    wall = lerp(face, base + 45.0f, m.joint);
  }
  return float((1 - outer) * wall + (outer - inner) * frame + (inner - mullion) * glass +
               mullion * 190.0);
}

float carBody(std::uint32_t seed, double s, double t, const Widths& w) {
  const float paint = 40.0f + 180.0f * hashUnit(0, 0, seed);
  float v = paint + 20.0f * (fbm(s, t, 2.0, 2, seed + 1u, w.noise) - 0.5f);
  v = lerp(v, paint * 0.5f, pulseCover(s + 0.3, w.s, w.inv_s, 1.6, 1 / 1.6, 0.03));  // panel gaps
  v = lerp(v, paint * 0.6f, bandCover(t, 0.43, 0.47, w.inv_t));                      // trim line
  return lerp(v, 35.0f, 1 - stepCover(t, 0.12, w.inv_t));  // bumper / sill
}

float carCabin(std::uint32_t seed, double s, double t, const Widths& w) {
  const float paint = 40.0f + 180.0f * hashUnit(0, 0, seed);
  const double pillar = pulseCover(s, w.s, w.inv_s, 1.1, 1 / 1.1, 0.12),
               sill = 1 - stepCover(t, 0.06, w.inv_t);
  const float glass = 30.0f + 60.0f * fbm(s, t, 1.2, 2, seed + 2u, w.noise);  // reflections
  return lerp(glass, paint, 1 - (1 - pillar) * (1 - sill));
}

float pole(double s, double t, const Widths& w) {
  const double band = pulseCover(t - 0.5, w.t, w.inv_t, 1.0, 1.0, 0.5);  // light 50 cm bands
  return 75.0f + 45.0f * float(band) + 20.0f * (fbm(s, t, 10.0, 2, 41u, w.noise) - 0.5f);
}
}  // namespace

float hashUnit(std::int64_t x, std::int64_t y, std::uint32_t seed) {
  // One mix of a linear combination with large odd constants: textures are evaluated about
  // 30 times per ray, so this is the renderer's hot spot.
  const std::uint32_t h = mix(static_cast<std::uint32_t>(x) * 0x8da6b343u ^
                              static_cast<std::uint32_t>(y) * 0xd8163841u ^ seed * 0xcb1ab31fu);
  return static_cast<float>(h >> 8) * (1.0f / 16777216.0f);
}

float albedo(Material material, std::uint32_t seed, double s, double t, Footprint footprint) {
  const Widths w(footprint);
  switch (material) {
    case Material::Road:
      return road(s, t, w);
    case Material::Marking:
      return 215.0f + 25.0f * (fbm(s, t, 6.0, 2, 51u, w.noise) - 0.5f);
    case Material::Kerb:
      return kerb(s, t, w);
    case Material::Sidewalk:
      return sidewalk(s, t, w);
    case Material::Facade:
      return facade(seed, s, t, w);
    case Material::CarBody:
      return carBody(seed, s, t, w);
    case Material::CarCabin:
      return carCabin(seed, s, t, w);
    case Material::Pole:
      return pole(s, t, w);
    case Material::Trunk:
      return 60.0f + 50.0f * fbm(s, t, 6.0, 3, seed, w.noise);
    case Material::Leaves:
      return 40.0f + 110.0f * fbm(s, t, 3.0, 3, seed, w.noise);
  }
  return 128.0f;
}

}  // namespace cnnsvo::synth::detail
