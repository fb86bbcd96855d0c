#pragma once
// Writes a synthetic drive in the KITTI odometry layout, so every reader and tool works on it:
//   DIR/image_0/%06d.png          8-bit grey
//   DIR/calib.txt                 P0..P3 (identical, zero baseline)
//   DIR/times.txt, DIR/poses.txt  10 Hz timestamps, ground-truth T_world_cam (KITTI 3x4)
//   DIR/depth_gt/depth_<i>.npy    float32 z-depth [m], 0-based frame number, sky = +inf
//   DIR/scene.json                seed, size, camera, path, faults, object counts (version)
#include <functional>
#include <nlohmann/json.hpp>
#include <string>

#include "cnnsvo/synth/synthetic_drive.hpp"

namespace cnnsvo::synth {

nlohmann::json describeScene(const SyntheticDrive& drive);

// Called after each written frame with (frames done, total).
using WriteProgress = std::function<void(size_t done, size_t total)>;

// Renders every frame and writes it, calling `progress` (may be empty) after each one;
// `version`, when given, is the writing program's build in scene.json. Throws InputError when a
// file cannot be written.
void writeKittiSequence(const std::string& dir, const SyntheticDrive& drive,
                        const WriteProgress& progress = {}, const std::string& version = "");

}  // namespace cnnsvo::synth
