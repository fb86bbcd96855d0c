#include "cnnsvo/io/dataset.hpp"

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <numeric>
#include <sstream>

#include <opencv2/imgproc.hpp>

#include "cnnsvo/error.hpp"
#include "cnnsvo/io/camera_files.hpp"
#include "cnnsvo/io/depth_map_io.hpp"
#include "cnnsvo/io/image_loading.hpp"
#include "datasets_internal.hpp"

namespace cnnsvo::io {

namespace fs = std::filesystem;

DatasetFormat parseDatasetFormat(const std::string& name) {
  if (name == "kitti") return DatasetFormat::Kitti;
  if (name == "robotcar") return DatasetFormat::RobotCar;
  if (name == "tum") return DatasetFormat::Tum;
  if (name == "euroc") return DatasetFormat::Euroc;
  if (name == "folder") return DatasetFormat::Folder;
  throw InputError("dataset format", "'" + name + "'", "one of kitti, robotcar, tum, euroc, folder");
}

std::string formatName(DatasetFormat format) {
  switch (format) {
    case DatasetFormat::Kitti: return "kitti";
    case DatasetFormat::RobotCar: return "robotcar";
    case DatasetFormat::Tum: return "tum";
    case DatasetFormat::Euroc: return "euroc";
    case DatasetFormat::Folder: return "folder";
  }
  return "unknown";
}

namespace {
bool hasTimestampsFile(const std::string& dir) {
  std::error_code ec;
  for (const auto& entry : fs::directory_iterator(dir, ec))
    if (entry.path().extension() == ".timestamps" && entry.is_regular_file(ec)) return true;
  return false;
}

DatasetFormat detectFormat(const std::string& dir) {
  using detail::isDirectory;
  using detail::isFile;
  using detail::joinPath;
  // KITTI's image_0/ or calib.txt makes it KITTI (times.txt alone may be an image folder's), so
  // that the KITTI reader names the file that is missing.
  if (isFile(joinPath(dir, "calib.txt")) || isDirectory(joinPath(dir, "image_0")))
    return DatasetFormat::Kitti;
  if (isDirectory(joinPath(dir, "stereo/centre")) || hasTimestampsFile(dir))
    return DatasetFormat::RobotCar;
  if (isFile(joinPath(dir, "rgb.txt"))) return DatasetFormat::Tum;
  if (isDirectory(joinPath(dir, "mav0"))) return DatasetFormat::Euroc;
  return DatasetFormat::Folder;
}
}  // namespace

DatasetFormat datasetFormat(const std::string& path, const DatasetOptions& options) {
  return options.format ? *options.format : detectFormat(path);
}

std::unique_ptr<Dataset> openDataset(const std::string& path, const DatasetOptions& options) {
  if (!detail::isDirectory(path)) throw InputError(path, "dataset", "an existing folder");
  const DatasetFormat format = datasetFormat(path, options);
  switch (format) {
    case DatasetFormat::Kitti: return detail::makeKittiDataset(path, options);
    case DatasetFormat::RobotCar: return detail::makeRobotCarDataset(path, options);
    case DatasetFormat::Tum: return detail::makeTumDataset(path, options);
    case DatasetFormat::Euroc: return detail::makeEurocDataset(path, options);
    case DatasetFormat::Folder: return detail::makeFolderDataset(path, options);
  }
  throw InputError(path, "dataset format", "one of kitti, robotcar, tum, euroc, folder");
}

namespace detail {

std::string joinPath(const std::string& a, const std::string& b) {
  return (fs::path(a) / b).string();
}

bool isDirectory(const std::string& path) {
  std::error_code ec;
  return fs::is_directory(path, ec);
}

bool isFile(const std::string& path) {
  std::error_code ec;
  return fs::is_regular_file(path, ec);
}

ListedDataset::ListedDataset(std::string name, geometry::PinholeCamera camera,
                             std::vector<FrameEntry> frames, DepthFolders depth,
                             std::string ground_truth_source, bool color)
    : name_(std::move(name)),
      camera_(std::move(camera)),
      frames_(std::move(frames)),
      depth_(std::move(depth)),
      ground_truth_source_(std::move(ground_truth_source)),
      color_(color) {}

cv::Mat ListedDataset::loadImage(const FrameEntry& entry) const {
  return fitImageToCamera(readImage(entry.image_path, color_), camera_, entry.image_path);
}

DatasetFrame ListedDataset::frame(size_t i) const {
  if (i >= frames_.size())
    throw InputError(name_, "frame index",
                     "an index below " + std::to_string(frames_.size()) + ", found " +
                         std::to_string(i));
  const FrameEntry& entry = frames_[i];
  DatasetFrame f;
  f.index = static_cast<int>(i);
  f.file_number = entry.file_number;
  f.timestamp = entry.timestamp;
  f.image_path = entry.image_path;
  f.T_world_cam_gt = entry.T_world_cam_gt;
  const cv::Mat image = loadImage(entry);
  if (image.type() == CV_8UC3) {
    f.color = image;
    cv::cvtColor(image, f.image, cv::COLOR_BGR2GRAY);
  } else {
    f.image = image;
  }
  if (!depth_.predicted.empty()) {
    f.depth_path = depthMapNames(depth_.predicted, entry.file_number);
    if (auto depth =
            readDepthMap(depth_.predicted, entry.file_number, camera_, DepthMapRole::Prior))
      f.depth = *depth;
  }
  if (!depth_.ground_truth.empty()) {
    if (auto depth = readDepthMap(depth_.ground_truth, entry.file_number, camera_))
      f.depth_gt = *depth;
  }
  return f;
}

std::optional<Trajectory> ListedDataset::groundTruth() const {
  Trajectory gt;
  gt.source = ground_truth_source_;
  for (size_t i = 0; i < frames_.size(); ++i) {
    if (!frames_[i].T_world_cam_gt) continue;
    gt.poses.push_back(*frames_[i].T_world_cam_gt);
    gt.times.push_back(frames_[i].timestamp);
    gt.frame_indices.push_back(static_cast<long>(i));
  }
  if (gt.poses.empty()) return std::nullopt;
  return gt;
}

std::string associateGroundTruth(std::vector<FrameEntry>& frames, const Trajectory& gt,
                                 TrajectoryFormat format, double max_diff) {
  if (format == TrajectoryFormat::Kitti || (!gt.hasTimes() && !gt.hasFrameIndices())) {
    if (gt.size() != frames.size())
      throw InputError(gt.source, "pose count",
                       std::to_string(frames.size()) + " poses (one per frame), found " +
                           std::to_string(gt.size()));
    for (size_t i = 0; i < frames.size(); ++i) frames[i].T_world_cam_gt = gt.poses[i];
    return gt.source;
  }
  if (!gt.hasTimes()) {  // kitti-index: pose k belongs to image number frame_indices[k]
    for (size_t k = 0; k < gt.size(); ++k) {
      const long number = gt.frame_indices[k];
      auto it = std::find_if(frames.begin(), frames.end(),
                             [&](const FrameEntry& e) { return e.file_number == number; });
      if (it == frames.end())
        throw InputError(gt.source, "frame index",
                         "frame numbers of the dataset's images, found " + std::to_string(number));
      it->T_world_cam_gt = gt.poses[k];
    }
    return gt.source;
  }
  // By time: nearest ground-truth time within max_diff.
  std::vector<size_t> order(gt.size());
  std::iota(order.begin(), order.end(), size_t{0});
  std::sort(order.begin(), order.end(), [&](size_t a, size_t b) { return gt.times[a] < gt.times[b]; });
  size_t matched = 0;
  for (auto& frame : frames) {
    auto it = std::lower_bound(order.begin(), order.end(), frame.timestamp,
                               [&](size_t k, double t) { return gt.times[k] < t; });
    double best = max_diff;
    std::optional<size_t> best_k;
    for (auto candidate : {it, it == order.begin() ? order.end() : std::prev(it)}) {
      if (candidate == order.end()) continue;
      const double diff = std::abs(gt.times[*candidate] - frame.timestamp);
      if (diff <= best) {
        best = diff;
        best_k = *candidate;
      }
    }
    if (best_k) {
      frame.T_world_cam_gt = gt.poses[*best_k];
      ++matched;
    }
  }
  if (matched == 0 && !frames.empty()) {
    std::ostringstream expected;
    expected.precision(15);
    expected << "times within " << max_diff << " s of the frame times (frames " << frames.front().timestamp
             << " .. " << frames.back().timestamp << " s, ground truth "
             << gt.times[order.front()] << " .. " << gt.times[order.back()]
             << " s); no frame matched";
    throw InputError(gt.source, "timestamps", expected.str());
  }
  return gt.source;
}

std::string attachGroundTruthFile(std::vector<FrameEntry>& frames, const std::string& path) {
  if (!isFile(path)) throw InputError(path, "ground truth", "an existing trajectory file");
  const TrajectoryFormat format = detectTrajectoryFormat(path);
  return associateGroundTruth(frames, readTrajectory(path, format), format);
}

void skipFrames(std::vector<FrameEntry>& frames, int skip, const std::string& source) {
  if (skip <= 0) return;
  if (static_cast<size_t>(skip) >= frames.size())
    throw InputError(source, "frame count",
                     "more than " + std::to_string(skip) + " frames (skip_frames), found " +
                         std::to_string(frames.size()));
  frames.erase(frames.begin(), frames.begin() + skip);
}

namespace {
std::string depthFolder(const std::string& dataset_dir, const std::string& option,
                        const std::string& option_name, const std::string& default_name) {
  if (!option.empty()) {
    if (!isDirectory(option))
      throw InputError(option, option_name, "an existing folder of depth maps");
    return option;
  }
  const std::string own = joinPath(dataset_dir, default_name);
  return isDirectory(own) ? own : std::string();
}
}  // namespace

DepthFolders depthFolders(const std::string& dataset_dir, const DatasetOptions& options) {
  return {depthFolder(dataset_dir, options.depth_dir, "depth_dir", "depth"),
          depthFolder(dataset_dir, options.depth_gt_dir, "depth_gt_dir", "depth_gt")};
}

geometry::PinholeCamera requireCameraYaml(const std::string& dataset_dir,
                                          const DatasetOptions& options,
                                          const std::string& format_name) {
  if (options.camera_yaml.empty())
    throw InputError(dataset_dir, "camera_yaml",
                     "a camera YAML file (the " + format_name +
                         " reader needs one; cnnsvo takes it as --camera FILE, a suite as camera:)");
  return loadCameraYaml(options.camera_yaml);
}

}  // namespace detail
}  // namespace cnnsvo::io
