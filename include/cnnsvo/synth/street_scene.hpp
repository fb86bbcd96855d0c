#pragma once
// A street laid out along a camera trajectory: road with lane markings, kerbs, sidewalks,
// building facades, parked cars, poles and trees, all as textured planar rectangles, so a ray
// hit is exact (depth ground truth) and the texture is fixed to the world (brightness constancy).
#include <cstdint>
#include <vector>

#include "cnnsvo/geometry/se3.hpp"

namespace cnnsvo::synth {

enum class Material : std::uint8_t {
  Road,
  Marking,
  Kerb,
  Sidewalk,
  Facade,
  CarBody,
  CarCabin,
  Pole,
  Trunk,
  Leaves
};

// Rectangle {origin + s * axis_s + t * axis_t : 0 <= s <= length_s, 0 <= t <= length_t} in
// world coordinates; axis_s and axis_t are orthonormal. Texture coordinates are (s, t) in metres,
// except for ground materials (Road, Sidewalk), whose texture is evaluated at the world (x, z)
// so that the overlapping segments of a bending road show the same texture.
struct Surface {
  geometry::Vec3 origin, axis_s, axis_t;
  double length_s = 0, length_t = 0;
  Material material = Material::Road;
  std::uint32_t texture_seed = 0;  // per object: shade, brick size, window grid
};

struct SceneOptions {
  std::uint32_t seed = 1;
  double camera_height_m = 1.65;  // road plane below the camera (KITTI)
  double ahead_m = 100.0;         // street continues this far past the last pose
  double behind_m = 20.0;         // and this far before the first
};

struct SceneCounts {
  int facades = 0, cars = 0, poles = 0, trees = 0, road_segments = 0, surfaces = 0;
};

struct StreetScene {
  std::vector<Surface> surfaces;
  SceneCounts counts;
};

// Lays the street out along the camera positions of `path` (T_world_cam, world y pointing
// down as for a KITTI camera). Deterministic for options.seed.
StreetScene buildStreetScene(const geometry::SE3Vector& path, const SceneOptions& options);

}  // namespace cnnsvo::synth
