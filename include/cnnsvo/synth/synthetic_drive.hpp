#pragma once
// A synthetic drive: camera, poses (ground truth), the street laid out along them, and how each
// frame's image and depth map are made. Frames render independently (any order, any subset).
#include <cstdint>
#include <opencv2/core.hpp>
#include <string>

#include "cnnsvo/geometry/pinhole_camera.hpp"
#include "cnnsvo/geometry/se3.hpp"
#include "cnnsvo/synth/image_formation.hpp"
#include "cnnsvo/synth/renderer.hpp"
#include "cnnsvo/synth/street_scene.hpp"

namespace cnnsvo::synth {

// KITTI-like camera at any size: fx = fy = 718.856 (KITTI 00-02), principal point at the image
// centre (cx = W/2, cy = H/2), no distortion.
geometry::PinholeCamera kittiLikeCamera(int width, int height);

// "WxH" with positive sizes up to io::kMaxImageSide (8192: larger images are refused on reading,
// so a drive rendered larger could not be read back); throws InputError(source, text, ...) otherwise.
cv::Size parseImageSize(const std::string& text, const std::string& source = "--size");

// Poses [first, first + frames) of a KITTI poses file, re-expressed so that the first taken
// camera is the world (T_world_cam = T_first^-1 * T). Throws InputError for an unreadable file
// or a range outside it.
geometry::SE3Vector trajectorySlice(const std::string& kitti_poses, int first, int frames);

struct DriveOptions {
  geometry::PinholeCamera camera = kittiLikeCamera(1241, 376);
  geometry::SE3Vector poses;  // T_world_cam per frame, world = first camera
  double rate_hz = 10.0;
  std::uint32_t seed = 1;        // scene layout and sensor noise
  std::string path_description;  // for scene.json: "curves", "kitti 00.txt frames 0-299", ...
  RenderOptions render;
  ImageFormationOptions formation;
};

struct DriveFrame {
  cv::Mat image;  // CV_8UC1
  cv::Mat depth;  // CV_32FC1 z-depth [m], +inf = sky
};

class SyntheticDrive {
 public:
  explicit SyntheticDrive(DriveOptions options);

  size_t size() const { return options_.poses.size(); }
  const DriveOptions& options() const { return options_; }
  const StreetScene& scene() const { return scene_; }
  DriveFrame render(int frame) const;

 private:
  DriveOptions options_;
  StreetScene scene_;
};

}  // namespace cnnsvo::synth
