#include "cnnsvo/synth/synthetic_drive.hpp"

#include "cnnsvo/error.hpp"
#include "cnnsvo/io/image_loading.hpp"
#include "cnnsvo/io/trajectory_io.hpp"

namespace cnnsvo::synth {

geometry::PinholeCamera kittiLikeCamera(int width, int height) {
  return geometry::PinholeCamera(width, height, 718.856, 718.856, 0.5 * width, 0.5 * height);
}

cv::Size parseImageSize(const std::string& text, const std::string& source) {
  const size_t x = text.find('x');
  const auto number = [](const std::string& s, int& out) {
    if (s.empty() || s.size() > 5 || s.find_first_not_of("0123456789") != std::string::npos)
      return false;
    out = std::stoi(s);
    return out >= 1 && out <= io::kMaxImageSide;
  };
  int w = 0, h = 0;
  if (x == std::string::npos || !number(text.substr(0, x), w) || !number(text.substr(x + 1), h))
    throw InputError(source, text,
                     "WIDTHxHEIGHT with both in 1.." + std::to_string(io::kMaxImageSide) +
                         " (an image the programs read back), e.g. 1241x376");
  return {w, h};
}

geometry::SE3Vector trajectorySlice(const std::string& kitti_poses, int first, int frames) {
  const io::Trajectory t = io::readTrajectory(kitti_poses, io::TrajectoryFormat::Kitti);
  if (first < 0 || frames < 1 || size_t(first) + size_t(frames) > t.size())
    throw InputError(
        kitti_poses,
        "frames " + std::to_string(first) + ".." + std::to_string(long(first) + frames - 1),
        "a frame range inside the file's " + std::to_string(t.size()) + " poses (0-based)");
  const geometry::SE3 T_first_world = t.poses[size_t(first)].inverse();
  geometry::SE3Vector poses;
  for (int i = 0; i < frames; ++i) poses.push_back(T_first_world * t.poses[size_t(first + i)]);
  return poses;
}

SyntheticDrive::SyntheticDrive(DriveOptions options) : options_(std::move(options)) {
  // A fault range beyond the drive is a mistake in the spec (a range of another drive), not a
  // no-op, and one that runs past the end would be recorded in scene.json as it was not applied.
  for (const ExposureFault& f : options_.formation.faults)
    if (f.last >= int(options_.poses.size()))
      throw InputError("--faults",
                       faultKindName(f.kind) + ":" + std::to_string(f.first) + "-" + std::to_string(f.last),
                       "a frame range within the drive's " + std::to_string(options_.poses.size()) +
                           " frames (0-" + std::to_string(options_.poses.size() - 1) + ")");
  SceneOptions scene;
  scene.seed = options_.seed;
  scene_ = buildStreetScene(options_.poses, scene);
}

DriveFrame SyntheticDrive::render(int frame) const {
  if (frame < 0 || size_t(frame) >= size())
    throw InputError("synthetic drive", "frame " + std::to_string(frame),
                     "a frame number below " + std::to_string(size()));
  const RenderedView view =
      renderView(scene_, options_.camera, options_.poses[size_t(frame)], options_.render);
  return {formImage(view.radiance, options_.camera, frame, options_.seed, options_.formation),
          view.depth};
}

}  // namespace cnnsvo::synth
