#include "cnnsvo/synth/sequence_writer.hpp"

#include <cstdio>
#include <filesystem>
#include <fstream>
#include <iomanip>
#include <opencv2/imgcodecs.hpp>
#include <ostream>

#include "cnnsvo/error.hpp"
#include "cnnsvo/io/depth_map_io.hpp"
#include "cnnsvo/io/image_loading.hpp"
#include "cnnsvo/io/trajectory_io.hpp"

namespace cnnsvo::synth {

namespace fs = std::filesystem;

namespace {
std::ofstream openForWriting(const fs::path& path) {
  std::ofstream out(path);
  if (!out) throw InputError(path.string(), "", "a writable file");
  out << std::setprecision(12);
  return out;
}

void writeCalib(const fs::path& path, const geometry::PinholeCamera& c) {
  std::ofstream out = openForWriting(path);
  for (int i = 0; i < 4; ++i)
    out << 'P' << i << ": " << c.fx() << " 0 " << c.cx() << " 0 0 " << c.fy() << ' ' << c.cy()
        << " 0 0 0 1 0\n";
}
}  // namespace

nlohmann::json describeScene(const SyntheticDrive& drive) {
  const DriveOptions& o = drive.options();
  const SceneCounts& n = drive.scene().counts;
  nlohmann::json faults = nlohmann::json::array();
  for (const ExposureFault& f : o.formation.faults)
    faults.push_back({{"kind", faultKindName(f.kind)},
                      {"first", f.first},
                      {"last", f.last},
                      {"value", f.value}});
  return {
      {"generator", "cnnsvo-synth"},
      {"seed", o.seed},
      {"size", std::to_string(o.camera.width()) + "x" + std::to_string(o.camera.height())},
      {"camera",
       {{"fx", o.camera.fx()},
        {"fy", o.camera.fy()},
        {"cx", o.camera.cx()},
        {"cy", o.camera.cy()}}},
      {"rate_hz", o.rate_hz},
      {"frames", drive.size()},
      {"path", o.path_description},
      {"supersampling", o.render.supersampling},
      {"max_range_m", o.render.max_range_m},
      {"noise_sigma", o.formation.noise_sigma},
      {"vignetting", o.formation.vignetting},
      {"faults", faults},
      {"depth",
       "depth_gt/depth_<i>.npy: float32 z-depth in metres of the pixel-centre ray, +inf = sky"},
      {"objects",
       {{"facades", n.facades},
        {"parked_cars", n.cars},
        {"poles", n.poles},
        {"trees", n.trees},
        {"road_segments", n.road_segments},
        {"surfaces", n.surfaces}}},
  };
}

void writeKittiSequence(const std::string& dir, const SyntheticDrive& drive,
                        const WriteProgress& progress, const std::string& version) {
  const fs::path root(dir);
  std::error_code ec;
  fs::create_directories(root / "image_0", ec);
  fs::create_directories(root / "depth_gt", ec);
  if (!fs::is_directory(root / "image_0") || !fs::is_directory(root / "depth_gt"))
    throw InputError(dir, "--out", "a folder that can be created and written");
  const DriveOptions& o = drive.options();
  writeCalib(root / "calib.txt", o.camera);
  {
    std::ofstream times = openForWriting(root / "times.txt");
    for (size_t i = 0; i < drive.size(); ++i)
      times << std::scientific << double(i) / o.rate_hz << '\n';
  }
  io::Trajectory truth;
  truth.poses = o.poses;
  io::writeTrajectory((root / "poses.txt").string(), truth, io::TrajectoryFormat::Kitti);
  nlohmann::json scene = describeScene(drive);
  if (!version.empty()) scene["version"] = version;  // the program's build, as in its other JSON
  openForWriting(root / "scene.json") << scene.dump(2) << '\n';
  for (size_t i = 0; i < drive.size(); ++i) {
    const DriveFrame f = drive.render(int(i));
    char name[32];
    std::snprintf(name, sizeof(name), "%06zu.png", i);
    const fs::path image_path = root / "image_0" / name;
    io::writePng(image_path.string(), f.image, "image");  // checked to its close, no libpng line
    io::writeNpy((root / "depth_gt" / ("depth_" + std::to_string(i) + ".npy")).string(), f.depth);
    if (progress) progress(i + 1, drive.size());
  }
}

}  // namespace cnnsvo::synth
