#pragma once
// The built-in default drive (and the suite's drives along KITTI trajectories): the project's own data, needing nothing outside the repository
// (procedural textures, a parametric path). Rendered on first use into a versioned cache folder
// and reused after; creation is atomic (render into a private temporary folder, then rename),
// so concurrent processes (parallel tests) never see or leave a half-written drive.
#include <cstdint>
#include <functional>
#include <string>

#include "cnnsvo/synth/parametric_path.hpp"

namespace cnnsvo::synth {

// Bump when the renderer's output changes, so stale caches are not reused.
constexpr int kBuiltinDriveVersion = 2;

struct BuiltinDriveSpec {
  int width = 1241, height = 376;  // KITTI-like camera (synthetic_drive.hpp)
  int frames = 300;                // 30 s at 10 Hz
  PathKind path = PathKind::Curves;
  std::uint32_t seed = 1;
  // Drive along frames [first, first + frames) of a KITTI poses file instead of `path`.
  std::string trajectory;
  int first = 0;
  // Exposure faults (image_formation.hpp parseFaultSpec), e.g. "blank:100-110".
  std::string faults;
};

// $CNNSVO_CACHE_DIR, else $XDG_CACHE_HOME/cnnsvo, else $HOME/.cache/cnnsvo, else
// <temp>/cnnsvo-cache.
std::string defaultCacheRoot();

// The folder name for a spec, e.g. "builtin-drive-v2-curves-1241x376-300f-seed1"; a trajectory
// drive is named after its file and first frame, and faults add a hash of their spec, so each
// distinct drive has its own cache folder.
std::string builtinDriveName(const BuiltinDriveSpec& spec);

// The KITTI-layout folder of the drive (with depth_gt/), rendered first if the cache lacks a
// complete one. `progress(done, total)` is called while rendering; an exception it throws stops
// the render, whose temporary folder is removed. Throws InputError if the cache folder cannot
// be written. Temporary folders of renders whose process died (a signal) are removed first.
std::string ensureBuiltinDrive(const BuiltinDriveSpec& spec, const std::string& cache_root,
                               const std::function<void(size_t, size_t)>& progress = {});

}  // namespace cnnsvo::synth
