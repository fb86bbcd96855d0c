#pragma once
// Datasets behind one interface: KITTI odometry, Oxford RobotCar, TUM RGB-D, EuRoC and a plain
// image folder. A dataset knows its camera, its frames (index, timestamp, image), and, where it
// has them, ground-truth poses and per-frame depth maps.
#include <memory>
#include <optional>
#include <string>

#include <opencv2/core.hpp>

#include "cnnsvo/geometry/pinhole_camera.hpp"
#include "cnnsvo/geometry/se3.hpp"
#include "cnnsvo/io/trajectory_io.hpp"

namespace cnnsvo::io {

enum class DatasetFormat { Kitti, RobotCar, Tum, Euroc, Folder };

// "kitti", "robotcar", "tum", "euroc", "folder"; throws InputError otherwise.
DatasetFormat parseDatasetFormat(const std::string& name);
std::string formatName(DatasetFormat format);

struct DatasetOptions {
  std::optional<DatasetFormat> format;  // detected from the folder's contents when empty
  std::string camera_yaml;    // camera file: required for RobotCar, TUM and folder; overrides
                              // KITTI calib.txt and EuRoC sensor.yaml
  std::string ground_truth;   // trajectory file overriding the dataset's own ground truth
                              // (plain KITTI: by order, counts must agree; with times: nearest
                              // frame time within 0.02 s; kitti-index: by image number)
  std::string depth_dir;      // per-frame depth maps, looked up by file_number; default
                              // DIR/depth when it exists
  std::string depth_gt_dir;   // ground-truth depth maps (synthetic drives), same format;
                              // default DIR/depth_gt when it exists
  bool color = false;         // KITTI: read image_2 (colour) instead of image_0
  int skip_frames = -1;       // frames skipped at the start; -1 = dataset default (RobotCar 200,
                              // others 0)
  int crop_width = 1248, crop_height = 376;  // RobotCar centre crop
  bool undistort = false;     // RobotCar: undistort with the YAML's distortion
};

struct DatasetFrame {
  int index = 0;             // 0-based position in this dataset (after skipped frames)
  int file_number = 0;       // number of the image in the dataset's own numbering
  double timestamp = 0.0;    // seconds
  cv::Mat image;             // CV_8UC1 grey at the camera size
  cv::Mat color;             // CV_8UC3 BGR at the camera size when the source is colour
  std::optional<geometry::SE3> T_world_cam_gt;  // EuRoC: the body (IMU) pose T_world_body,
                                                // no body-camera extrinsic applied
  cv::Mat depth;             // CV_32FC1 z-depth in metres at the camera size, NaN = none;
                             // empty when the dataset has no depth for this frame
  cv::Mat depth_gt;          // ground-truth depth, same conventions (non-finite, e.g. sky,
                             // reads as NaN); empty when there is none
  std::string image_path;
  std::string depth_path;    // the depth map's file, or the files looked for when `depth` is
                             // empty; empty when the dataset has no depth folder
};

class Dataset {
 public:
  virtual ~Dataset() = default;
  virtual std::string name() const = 0;  // e.g. "KITTI odometry /data/sequences/00"
  virtual const geometry::PinholeCamera& camera() const = 0;
  virtual size_t size() const = 0;
  // Loads frame i (0 <= i < size()); throws InputError for a missing or corrupt image or one
  // whose size does not fit the camera (see fitImageToCamera).
  virtual DatasetFrame frame(size_t i) const = 0;
  // Ground truth of the frames that have it (times = frame timestamps, frame_indices = frame
  // index); nullopt when the dataset has none.
  virtual std::optional<Trajectory> groundTruth() const = 0;
};

std::unique_ptr<Dataset> openDataset(const std::string& path, const DatasetOptions& options = {});
// The format openDataset reads `path` as: the options' or the one detected from its contents.
DatasetFormat datasetFormat(const std::string& path, const DatasetOptions& options = {});

}  // namespace cnnsvo::io
