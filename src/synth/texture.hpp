#pragma once
// Procedural albedo of the street's materials, evaluated in surface coordinates (metres), so it is
// fixed to the world: value noise at several scales for gradients, and sharp-edged patterns
// (bricks, windows, slabs, repair patches) for corners. Pure functions of (material, seed, s, t).
#include <cstdint>

#include "cnnsvo/synth/street_scene.hpp"

namespace cnnsvo::synth::detail {

// Grey albedo in [0, 255] (before lighting and exposure).
float albedo(Material material, std::uint32_t seed, double s, double t);

// Integer hash to [0, 1); the basis of every random choice in textures.
float hashUnit(std::int64_t x, std::int64_t y, std::uint32_t seed);

}  // namespace cnnsvo::synth::detail
