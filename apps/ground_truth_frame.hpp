#pragma once
// A dataset frame with what judging against the truth needs, for the programs that do
// (cnnsvo-bench-tracking, cnnsvo-convergence): its ground-truth pose and depth, which a drive
// written by cnnsvo-synth has, and the dataset's own depth prior (depth/) where present.
#include <filesystem>
#include <string>

#include "cnnsvo/error.hpp"
#include "cnnsvo/io/dataset.hpp"

namespace cnnsvo::apps {

struct GroundTruthFrame {
  cv::Mat image, depth_gt;
  cv::Mat depth_prior;  // empty when the dataset has no depth/
  geometry::SE3 T_world_cam;
};

// Frame i of `dataset` (opened from `path`); throws InputError naming the frame when its
// ground-truth depth or pose is missing, or its depth prior where `path` has a depth/ folder.
inline GroundTruthFrame readGroundTruthFrame(const io::Dataset& dataset, size_t i, const std::string& path) {
  io::DatasetFrame d = dataset.frame(i);
  const std::string where = path + " frame " + std::to_string(d.file_number);
  if (d.depth_gt.empty())
    throw InputError(where, "depth_gt", "a ground-truth depth map (a drive written by cnnsvo-synth)");
  if (!d.T_world_cam_gt) throw InputError(where, "ground-truth pose", "a pose for every frame");
  // A dataset with a depth/ folder gives every frame its prior from there: a frame without its
  // map would take the simulated network's instead, two priors mixed in one figure.
  if (d.depth.empty() && std::filesystem::is_directory(std::filesystem::path(path) / "depth"))
    throw InputError(where, "depth prior",
                     "a depth map in " + path + "/depth (or no depth/ folder: the simulated network)");
  return {d.image, d.depth_gt, d.depth, *d.T_world_cam_gt};
}

}  // namespace cnnsvo::apps
