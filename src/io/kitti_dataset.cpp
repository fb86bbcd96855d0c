// KITTI odometry: SEQ/image_0 (grey) or SEQ/image_2 (colour) with %06d.png, calib.txt (P0 / P2),
// times.txt; ground truth from --ground-truth, SEQ/poses.txt, or the benchmark layout
// dataset/sequences/NN + dataset/poses/NN.txt; depth maps from --depth-dir or SEQ/depth.
#include <cstdio>
#include <filesystem>

#include "cnnsvo/error.hpp"
#include "cnnsvo/io/camera_files.hpp"
#include "cnnsvo/io/image_loading.hpp"
#include "cnnsvo/io/text_table.hpp"
#include "datasets_internal.hpp"

namespace cnnsvo::io::detail {

namespace {
namespace fs = std::filesystem;

std::string imageName(int number) {
  char name[32];
  std::snprintf(name, sizeof(name), "%06d.png", number);
  return name;
}

// SEQ/../../poses/NN.txt, NN being the sequence folder's name.
std::string benchmarkPosesPath(const std::string& seq) {
  fs::path p = fs::absolute(fs::path(seq)).lexically_normal();
  if (p.filename().empty()) p = p.parent_path();  // trailing separator
  return (p.parent_path().parent_path() / "poses" / (p.filename().string() + ".txt")).string();
}
// Images named %06d.png in `dir`.
size_t countKittiImages(const std::string& dir) {
  size_t n = 0;
  std::error_code ec;
  for (const auto& entry : fs::directory_iterator(dir, ec)) {
    const std::string name = entry.path().filename().string();
    if (name.size() == 10 && name.compare(6, 4, ".png") == 0 &&
        name.find_first_not_of("0123456789") == 6)
      ++n;
  }
  return n;
}
}  // namespace

std::unique_ptr<Dataset> makeKittiDataset(const std::string& seq, const DatasetOptions& options) {
  const std::string image_dir = joinPath(seq, options.color ? "image_2" : "image_0");
  if (!isDirectory(image_dir))
    throw InputError(image_dir, "image folder",
                     std::string("a folder of %06d.png ") + (options.color ? "colour" : "grey") +
                         " images (KITTI odometry sequence layout)");
  const std::string times_path = joinPath(seq, "times.txt");
  if (!isFile(times_path))
    throw InputError(times_path, "times.txt", "a KITTI times file (one timestamp per frame)");
  const std::vector<double> times = readTimes(times_path);

  std::vector<FrameEntry> frames(times.size());
  for (size_t i = 0; i < times.size(); ++i) {
    frames[i].file_number = static_cast<int>(i);
    frames[i].timestamp = times[i];
    frames[i].image_path = joinPath(image_dir, imageName(static_cast<int>(i)));
    if (!isFile(frames[i].image_path))
      throw InputError(frames[i].image_path, "image",
                       "an image for every line of " + times_path + " (" +
                           std::to_string(times.size()) + " frames)");
  }
  // An image without its line in times.txt means the two come from different sequences (or the
  // file broke off), which would silently drop frames and shift the ground truth's association.
  const size_t images = countKittiImages(image_dir);
  if (images > times.size())
    throw InputError(times_path, "line count",
                     "one time per image of " + image_dir + " (" + std::to_string(images) +
                         " images), found " + std::to_string(times.size()));

  const auto camera = [&]() {
    if (!options.camera_yaml.empty()) return loadCameraYaml(options.camera_yaml);
    const std::string calib = joinPath(seq, "calib.txt");
    if (!isFile(calib))
      throw InputError(calib, "calib.txt",
                       "a KITTI calibration file with P0..P3 (or give a camera YAML)");
    const cv::Mat first = readImage(frames[0].image_path, options.color);
    return loadKittiCalib(calib, options.color ? 2 : 0, first.cols, first.rows);
  }();

  std::string gt_source;
  std::string gt_path = options.ground_truth;
  if (gt_path.empty() && isFile(joinPath(seq, "poses.txt"))) gt_path = joinPath(seq, "poses.txt");
  if (gt_path.empty() && isFile(benchmarkPosesPath(seq))) gt_path = benchmarkPosesPath(seq);
  if (!gt_path.empty()) gt_source = attachGroundTruthFile(frames, gt_path);

  skipFrames(frames, options.skip_frames, times_path);
  return std::make_unique<ListedDataset>("KITTI odometry " + seq, camera, std::move(frames),
                                         depthFolders(seq, options), gt_source, options.color);
}

}  // namespace cnnsvo::io::detail
