#include "texture.hpp"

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

std::int64_t floorInt(double v) { return static_cast<std::int64_t>(std::floor(v)); }

float smooth(float f) { return f * f * (3.0f - 2.0f * f); }

// Lattice value noise in [0, 1): smooth, band-limited around one cycle per lattice unit.
float valueNoise(double x, double y, std::uint32_t seed) {
  const std::int64_t ix = floorInt(x), iy = floorInt(y);
  const float fx = smooth(static_cast<float>(x - double(ix)));
  const float fy = smooth(static_cast<float>(y - double(iy)));
  const float a = hashUnit(ix, iy, seed), b = hashUnit(ix + 1, iy, seed);
  const float c = hashUnit(ix, iy + 1, seed), d = hashUnit(ix + 1, iy + 1, seed);
  return (a + (b - a) * fx) * (1 - fy) + (c + (d - c) * fx) * fy;
}

// Octaves of value noise in [0, 1), the finest first scale `frequency` cycles per metre.
float fbm(double x, double y, double frequency, int octaves, std::uint32_t seed) {
  float sum = 0, norm = 0, amplitude = 1;
  for (int o = 0; o < octaves; ++o) {
    sum += amplitude * valueNoise(x * frequency, y * frequency, seed + 977u * std::uint32_t(o));
    norm += amplitude;
    amplitude *= 0.5f;
    frequency *= 2.0;
  }
  return sum / norm;
}

bool inRange(double v, double lo, double hi) { return v >= lo && v < hi; }

// Asphalt: grain at 2-16 cm, tone at metres, and darker rectangular repair patches (corners).
float road(double x, double z) {
  float v = 95.0f + 55.0f * (fbm(x, z, 6.0, 3, 11u) - 0.5f) +
            30.0f * (valueNoise(x * 0.4, z * 0.4, 12u) - 0.5f);
  const double cell = 4.0;
  const std::int64_t cx = floorInt(x / cell), cz = floorInt(z / cell);
  if (hashUnit(cx, cz, 13u) < 0.35f) {
    const double u = x / cell - double(cx), w = z / cell - double(cz);
    const double u0 = 0.1 + 0.3 * hashUnit(cx, cz, 14u), w0 = 0.1 + 0.3 * hashUnit(cx, cz, 15u);
    if (inRange(u, u0, u0 + 0.4) && inRange(w, w0, w0 + 0.45)) v -= 28.0f;
  }
  return v;
}

// Paving slabs of 60 cm with dark joints and per-slab shade.
float sidewalk(double x, double z) {
  const double slab = 0.6;
  const std::int64_t ix = floorInt(x / slab), iz = floorInt(z / slab);
  const double u = x / slab - double(ix), w = z / slab - double(iz);
  if (u < 0.04 || w < 0.04) return 70.0f;
  return 125.0f + 50.0f * (hashUnit(ix, iz, 21u) - 0.5f) + 30.0f * (fbm(x, z, 5.0, 2, 22u) - 0.5f);
}

float kerb(double s, double t) {
  const std::int64_t block = floorInt(s);
  if (s - double(block) < 0.03) return 60.0f;
  return 165.0f + 50.0f * (hashUnit(block, 0, 31u) - 0.5f) +
         25.0f * (fbm(s, t, 8.0, 2, 32u) - 0.5f);
}

// Brick wall with a grid of windows (upper floors) and shop windows / doors (ground floor);
// each building draws its tone, window spacing and brick size from its seed.
float facade(std::uint32_t seed, double s, double t) {
  const float base = 80.0f + 100.0f * hashUnit(0, 0, seed);
  const double spacing = 2.5 + 1.5 * hashUnit(1, 0, seed);
  const double floor_h = 3.0 + 0.6 * hashUnit(2, 0, seed);
  const std::int64_t column = floorInt(s / spacing), storey = floorInt(t / floor_h);
  const double u = s - double(column) * spacing, w = t - double(storey) * floor_h;
  const double win_w = 0.45 * spacing, u0 = 0.5 * (spacing - win_w);
  if (storey == 0) {
    const bool door = hashUnit(column, 7, seed) < 0.3f;
    const double top = door ? 2.2 : 2.4, bottom = door ? 0.0 : 0.7;
    if (inRange(u, u0 - 0.08, u0 + win_w + 0.08) && inRange(w, bottom - 0.08, top + 0.08)) {
      if (!inRange(u, u0, u0 + win_w) || !inRange(w, bottom, top)) return 210.0f;  // frame
      return door ? 45.0f + 20.0f * hashUnit(column, 8, seed)
                  : 35.0f + 50.0f * fbm(s, t, 1.5, 2, seed + 5u);
    }
  } else if (hashUnit(column, storey, seed + 1u) > 0.08f) {  // a few bricked-up windows
    if (inRange(u, u0 - 0.07, u0 + win_w + 0.07) && inRange(w, 0.85, 2.45)) {
      if (!inRange(u, u0, u0 + win_w) || !inRange(w, 0.92, 2.38)) return 215.0f;  // frame
      if (std::abs(u - (u0 + 0.5 * win_w)) < 0.03) return 190.0f;                 // mullion
      return 30.0f + 70.0f * fbm(s, t, 0.8, 2, seed + 6u) +
             25.0f * hashUnit(column, storey, seed + 2u);
    }
  }
  // Bricks: 7.5 cm courses, 24 cm bricks offset every other course, light mortar.
  const double course = 0.075, brick = 0.24 + 0.06 * hashUnit(3, 0, seed);
  const std::int64_t row = floorInt(t / course);
  const double shifted = s + ((row & 1) ? 0.5 * brick : 0.0);
  const std::int64_t b = floorInt(shifted / brick);
  const double bu = shifted - double(b) * brick, bw = t - double(row) * course;
  if (bu < 0.012 || bw < 0.012) return base + 45.0f;
  return base + 40.0f * (hashUnit(b, row, seed + 3u) - 0.5f) +
         30.0f * (fbm(s, t, 0.5, 2, seed + 4u) - 0.5f);
}

float carBody(std::uint32_t seed, double s, double t) {
  const float paint = 40.0f + 180.0f * hashUnit(0, 0, seed);
  if (t < 0.12) return 35.0f;                                         // bumper / sill
  if (std::abs(t - 0.45) < 0.02) return paint * 0.6f;                 // trim line
  if (std::fmod(std::abs(s) + 0.3, 1.6) < 0.03) return paint * 0.5f;  // panel gaps
  return paint + 20.0f * (fbm(s, t, 2.0, 2, seed + 1u) - 0.5f);
}

float carCabin(std::uint32_t seed, double s, double t) {
  const float paint = 40.0f + 180.0f * hashUnit(0, 0, seed);
  if (std::fmod(s, 1.1) < 0.12 || t < 0.06) return paint;  // pillars and sill
  return 30.0f + 60.0f * fbm(s, t, 1.2, 2, seed + 2u);     // glass with reflections
}

float pole(double s, double t) {
  const bool band = (floorInt(t / 0.5) & 1) != 0;
  return (band ? 120.0f : 75.0f) + 20.0f * (fbm(s, t, 10.0, 2, 41u) - 0.5f);
}
}  // namespace

float hashUnit(std::int64_t x, std::int64_t y, std::uint32_t seed) {
  // One mix of a linear combination with large odd constants: textures are evaluated about
  // 30 times per ray, so this is the renderer's hot spot.
  const std::uint32_t h = mix(static_cast<std::uint32_t>(x) * 0x8da6b343u ^
                              static_cast<std::uint32_t>(y) * 0xd8163841u ^ seed * 0xcb1ab31fu);
  return static_cast<float>(h >> 8) * (1.0f / 16777216.0f);
}

float albedo(Material material, std::uint32_t seed, double s, double t) {
  switch (material) {
    case Material::Road:
      return road(s, t);
    case Material::Marking:
      return 215.0f + 25.0f * (fbm(s, t, 6.0, 2, 51u) - 0.5f);
    case Material::Kerb:
      return kerb(s, t);
    case Material::Sidewalk:
      return sidewalk(s, t);
    case Material::Facade:
      return facade(seed, s, t);
    case Material::CarBody:
      return carBody(seed, s, t);
    case Material::CarCabin:
      return carCabin(seed, s, t);
    case Material::Pole:
      return pole(s, t);
    case Material::Trunk:
      return 60.0f + 50.0f * fbm(s, t, 6.0, 3, seed);
    case Material::Leaves:
      return 40.0f + 110.0f * fbm(s, t, 3.0, 3, seed);
  }
  return 128.0f;
}

}  // namespace cnnsvo::synth::detail
