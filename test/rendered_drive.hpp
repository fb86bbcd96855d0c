#pragma once
// The parametric curves drive (synth's defaults: KITTI-like camera at 1241x376, 10 m/s, 10 Hz),
// rendered in memory once for a test: its options (poses, camera) and every frame.
#include <cstdint>
#include <string>
#include <vector>

#include "cnnsvo/synth/image_formation.hpp"
#include "cnnsvo/synth/parametric_path.hpp"
#include "cnnsvo/synth/synthetic_drive.hpp"

namespace cnnsvo::test {

struct RenderedDrive {
  synth::DriveOptions options;
  std::vector<synth::DriveFrame> frames;
};

// `faults` as cnnsvo-synth --faults takes them ("" for none).
inline RenderedDrive renderDrive(int frames, double speed_mps = 10.0, const std::string& faults = "") {
  RenderedDrive d;
  synth::PathOptions path;
  path.frames = frames;
  path.speed_mps = speed_mps;
  d.options.poses = synth::makeParametricPath(path);
  d.options.formation.faults = synth::parseFaultSpec(faults);
  const synth::SyntheticDrive drive(d.options);
  for (int i = 0; i < frames; ++i) d.frames.push_back(drive.render(i));
  return d;
}

// The first `rendered` frames of cnnsvo-bench-tracking's scene `seed`: its 100-frame path (the
// path's shape depends on its length) through the street of that seed.
inline RenderedDrive renderBenchmarkScene(std::uint32_t seed, int rendered) {
  RenderedDrive d;
  d.options.seed = seed;
  synth::PathOptions path;
  path.frames = 100;
  d.options.poses = synth::makeParametricPath(path);
  const synth::SyntheticDrive drive(d.options);
  for (int i = 0; i < rendered; ++i) d.frames.push_back(drive.render(i));
  return d;
}

}  // namespace cnnsvo::test
