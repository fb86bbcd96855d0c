#pragma once
// Procedural albedo of the street's materials, evaluated in surface coordinates (metres), so it is
// fixed to the world: value noise at several scales for gradients, and sharp-edged patterns
// (bricks, windows, slabs, repair patches) for corners. Pure functions of (material, seed, s, t)
// and the filter footprint.
//
// Band limiting: each lookup is box-filtered over the footprint of the pixel on the surface, the
// way a camera integrates over its pixel, so that every frame sees the same band-limited signal
// whatever its sampling: noise octaves finer than about two footprints fade to their mean, step
// edges (mortar, joints, frames, patches) are integrated analytically over the footprint (a
// linear ramp as wide as the footprint, at least kMinEdgeWidth), and per-cell random shades are
// averaged over the cells the footprint covers, fading to their mean once it spans a cell.
#include <cstdint>

#include "cnnsvo/synth/street_scene.hpp"

namespace cnnsvo::synth::detail {

// Width [m] along the texture's s and t axes of the surface area one lookup stands for
// (0 = point sampling).
struct Footprint {
  double s = 0, t = 0;
};

// Physical width [m] of a sharp edge in the texture: the least ramp width of a filtered step.
constexpr double kMinEdgeWidth = 0.004;

// Grey albedo in [0, 255] (before lighting and exposure), box-filtered over `footprint`.
float albedo(Material material, std::uint32_t seed, double s, double t, Footprint footprint = {});

// Integer hash to [0, 1); the basis of every random choice in textures.
float hashUnit(std::int64_t x, std::int64_t y, std::uint32_t seed);

}  // namespace cnnsvo::synth::detail
