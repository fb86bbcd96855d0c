#pragma once
// Shared machinery of the dataset readers (not part of the public interface): a dataset that is
// a list of image files with timestamps and optional ground truth, the ground-truth association
// rules, and one factory per format.
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "cnnsvo/io/dataset.hpp"

namespace cnnsvo::io::detail {

// Frames closer than this to a ground-truth time get that pose (TUM, EuRoC, RobotCar).
constexpr double kGroundTruthMaxTimeDiff = 0.02;

struct FrameEntry {
  int file_number = 0;   // the dataset's own numbering (depth maps are looked up with it)
  double timestamp = 0;  // seconds
  std::string image_path;
  std::optional<geometry::SE3> T_world_cam_gt;
};

// Folders of per-frame depth maps; empty = none.
struct DepthFolders {
  std::string predicted;     // DIR/depth or options.depth_dir (e.g. offline CNN output)
  std::string ground_truth;  // DIR/depth_gt or options.depth_gt_dir (synthetic drives)
};

// A dataset made of image files. frame() loads the image with loadImage(), splits it into grey
// (and colour when the source is colour) and attaches the depth map of depth_dir, if any.
class ListedDataset : public Dataset {
 public:
  ListedDataset(std::string name, geometry::PinholeCamera camera, std::vector<FrameEntry> frames,
                DepthFolders depth, std::string ground_truth_source, bool color);

  std::string name() const override { return name_; }
  const geometry::PinholeCamera& camera() const override { return camera_; }
  size_t size() const override { return frames_.size(); }
  DatasetFrame frame(size_t i) const override;
  std::optional<Trajectory> groundTruth() const override;

 protected:
  // The image of `entry`, 8-bit grey or BGR, at the camera size. Default: readImage with the
  // colour flag, then fitImageToCamera.
  virtual cv::Mat loadImage(const FrameEntry& entry) const;
  bool color() const { return color_; }

 private:
  std::string name_;
  geometry::PinholeCamera camera_;
  std::vector<FrameEntry> frames_;
  DepthFolders depth_;
  std::string ground_truth_source_;
  bool color_;
};

// Ground truth to frames: plain KITTI (12 columns) by order, the counts must agree;
// kitti-index by frame number (file_number); formats with times by nearest time within
// max_diff (an error when no frame matches). Returns the trajectory's source.
std::string associateGroundTruth(std::vector<FrameEntry>& frames, const Trajectory& gt,
                                 TrajectoryFormat format,
                                 double max_diff = kGroundTruthMaxTimeDiff);
// Reads `path` (format detected) and associates it as above.
std::string attachGroundTruthFile(std::vector<FrameEntry>& frames, const std::string& path);

// Drops the first `skip` frames; an error naming `source` when that leaves none.
void skipFrames(std::vector<FrameEntry>& frames, int skip, const std::string& source);

// options.depth_dir / depth_gt_dir (must exist) or DIR/depth / DIR/depth_gt when they are
// folders; empty = no such depth.
DepthFolders depthFolders(const std::string& dataset_dir, const DatasetOptions& options);

// The camera of options.camera_yaml; an error naming the dataset folder when it is not given.
geometry::PinholeCamera requireCameraYaml(const std::string& dataset_dir,
                                          const DatasetOptions& options,
                                          const std::string& format_name);

// Path helpers.
std::string joinPath(const std::string& a, const std::string& b);
bool isDirectory(const std::string& path);
bool isFile(const std::string& path);

std::unique_ptr<Dataset> makeKittiDataset(const std::string& path, const DatasetOptions& options);
std::unique_ptr<Dataset> makeRobotCarDataset(const std::string& path,
                                             const DatasetOptions& options);
std::unique_ptr<Dataset> makeTumDataset(const std::string& path, const DatasetOptions& options);
std::unique_ptr<Dataset> makeEurocDataset(const std::string& path, const DatasetOptions& options);
std::unique_ptr<Dataset> makeFolderDataset(const std::string& path,
                                           const DatasetOptions& options);

}  // namespace cnnsvo::io::detail
