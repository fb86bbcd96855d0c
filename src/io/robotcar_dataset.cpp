// Oxford RobotCar: DIR/stereo/centre/<timestamp>.png (raw Bayer GBRG, 8-bit) listed by the
// timestamps file (DIR/stereo.timestamps, lines "timestamp_us chunk"). Images are demosaiced,
// optionally undistorted, and centre-cropped to the camera size (default 1248x376). Images that
// are already 3-channel, or grey at the crop size, were processed before (dataset SDK) and are
// not demosaiced again. With undistort the camera claims no distortion, so every image is
// undistorted, demosaiced or not; one already cropped to the camera size is refused (its
// outer pixels, which the undistortion samples, are gone, and whether it was undistorted is
// unknown). The first skip_frames frames (default 200) are dropped; timestamps are seconds
// relative to the first frame kept, as in the reference ground truth.
#include <algorithm>
#include <filesystem>

#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "cnnsvo/error.hpp"
#include "cnnsvo/io/camera_files.hpp"
#include "cnnsvo/io/image_loading.hpp"
#include "cnnsvo/io/text_table.hpp"
#include "datasets_internal.hpp"

namespace cnnsvo::io::detail {

namespace {
namespace fs = std::filesystem;

constexpr int kDefaultSkipFrames = 200;

std::string sizeText(int w, int h) { return std::to_string(w) + "x" + std::to_string(h); }

std::string findTimestampsFile(const std::string& dir) {
  const std::string stereo = joinPath(dir, "stereo.timestamps");
  if (isFile(stereo)) return stereo;
  std::vector<std::string> found;
  std::error_code ec;
  for (const auto& entry : fs::directory_iterator(dir, ec))
    if (entry.path().extension() == ".timestamps" && entry.is_regular_file(ec))
      found.push_back(entry.path().string());
  if (found.size() == 1) return found[0];
  throw InputError(stereo, "timestamps file",
                   found.empty() ? "stereo.timestamps (lines 'timestamp_us chunk')"
                                 : "stereo.timestamps when the folder has several *.timestamps files");
}

// Up to 18 digits: every such number fits a long long (RobotCar's microseconds have 16).
bool isIntegerToken(const std::string& token) {
  return !token.empty() && token.size() <= 18 &&
         std::all_of(token.begin(), token.end(), [](char c) { return c >= '0' && c <= '9'; });
}

class RobotCarDataset : public ListedDataset {
 public:
  RobotCarDataset(std::string name, geometry::PinholeCamera camera, std::vector<FrameEntry> frames,
                  DepthFolders depth, std::string gt_source, bool undistort,
                  geometry::Distortion distortion)
      : ListedDataset(std::move(name), std::move(camera), std::move(frames), std::move(depth),
                      std::move(gt_source), true),
        undistort_(undistort) {
    if (!undistort_) return;
    // Undistortion map in crop pixels: output pixel -> undistorted unit plane (the crop's
    // intrinsics) -> distorted pixel of the same camera with the YAML's distortion. Shifted by
    // the crop offset at load time, it samples the full (uncropped) image.
    const auto& cam = this->camera();
    const geometry::PinholeCamera distorted(cam.width(), cam.height(), cam.fx(), cam.fy(),
                                            cam.cx(), cam.cy(), distortion);
    map_x_.create(cam.height(), cam.width(), CV_32FC1);
    map_y_.create(cam.height(), cam.width(), CV_32FC1);
    for (int v = 0; v < cam.height(); ++v)
      for (int u = 0; u < cam.width(); ++u) {
        const geometry::Vec2 px = distorted.projectUnitPlane(
            geometry::Vec2((u - cam.cx()) / cam.fx(), (v - cam.cy()) / cam.fy()));
        map_x_.at<float>(v, u) = static_cast<float>(px.x());
        map_y_.at<float>(v, u) = static_cast<float>(px.y());
      }
  }

 protected:
  cv::Mat loadImage(const FrameEntry& entry) const override {
    const std::string& path = entry.image_path;
    cv::Mat image = decodeImageFile(path, cv::IMREAD_UNCHANGED);
    if (image.depth() != CV_8U)
      throw InputError(path, "image type", "8-bit Bayer, grey or BGR image");
    const int cw = camera().width(), ch = camera().height();
    const bool processed = image.channels() == 3 || (image.cols == cw && image.rows == ch);
    if (image.channels() == 4) {
      cv::cvtColor(image, image, cv::COLOR_BGRA2BGR);
    } else if (!processed) {
      // RobotCar's stereo cameras have a GBRG mosaic (row 0: G B, row 1: R G). OpenCV names
      // Bayer patterns by the second row's 2nd/3rd pixels, so GBRG is COLOR_BayerGR2BGR
      // (alias COLOR_BayerGBRG2BGR); COLOR_BayerGB2BGR would be GRBG.
      cv::Mat bgr;
      cv::cvtColor(image, bgr, cv::COLOR_BayerGBRG2BGR);
      image = bgr;
    }
    if (image.cols < cw || image.rows < ch)
      throw InputError(path, "image size",
                       "at least the crop size " + sizeText(cw, ch) + ", found " +
                           sizeText(image.cols, image.rows));
    const int x0 = (image.cols - cw) / 2, y0 = (image.rows - ch) / 2;
    if (undistort_) {
      if (image.cols == cw && image.rows == ch)
        throw InputError(path, "image size",
                         "a full-size image to undistort (larger than the crop " + sizeText(cw, ch) +
                             "); this one is cropped already: leave undistort off for it");
      cv::Mat undistorted;
      cv::remap(image, undistorted, map_x_ + static_cast<float>(x0), map_y_ + static_cast<float>(y0),
                cv::INTER_LINEAR, cv::BORDER_CONSTANT);
      return undistorted;
    }
    return image(cv::Rect(x0, y0, cw, ch)).clone();
  }

 private:
  bool undistort_;
  cv::Mat map_x_, map_y_;  // undistortion map of the crop (CV_32FC1), when undistort_
};
}  // namespace

std::unique_ptr<Dataset> makeRobotCarDataset(const std::string& dir,
                                             const DatasetOptions& options) {
  const std::string stamps_path = findTimestampsFile(dir);
  const std::string centre = joinPath(dir, "stereo/centre");
  const std::string image_dir = isDirectory(centre) ? centre : dir;

  geometry::PinholeCamera yaml_camera = requireCameraYaml(dir, options, "RobotCar");
  if (yaml_camera.width() != options.crop_width || yaml_camera.height() != options.crop_height)
    throw InputError(options.camera_yaml, "cam_width/cam_height",
                     "the crop size " + sizeText(options.crop_width, options.crop_height) +
                         ", found " + sizeText(yaml_camera.width(), yaml_camera.height()));
  const geometry::Distortion distortion = yaml_camera.distortion();
  // Undistorted images are described by the same intrinsics without distortion.
  const geometry::PinholeCamera camera =
      options.undistort ? geometry::PinholeCamera(yaml_camera.width(), yaml_camera.height(),
                                                  yaml_camera.fx(), yaml_camera.fy(),
                                                  yaml_camera.cx(), yaml_camera.cy())
                        : yaml_camera;

  const TextTable table = readTextTable(stamps_path);
  std::vector<FrameEntry> frames;
  std::vector<long long> stamps_us;
  for (const auto& row : table.rows) {
    if (!isIntegerToken(row.tokens[0]))
      throw InputError(stamps_path + ":" + std::to_string(row.line), "timestamp",
                       "an integer timestamp in microseconds (at most 18 digits), found '" + row.tokens[0] + "'");
    const long long stamp_us = std::stoll(row.tokens[0]);
    if (!stamps_us.empty())
      requireLaterTime(double(stamps_us.back()), double(stamp_us), stamps_path + ":" + std::to_string(row.line));
    FrameEntry entry;
    entry.file_number = static_cast<int>(frames.size());
    entry.image_path = joinPath(image_dir, row.tokens[0] + ".png");
    stamps_us.push_back(stamp_us);
    frames.push_back(std::move(entry));
  }
  const int skip = options.skip_frames < 0 ? kDefaultSkipFrames : options.skip_frames;
  skipFrames(frames, skip, stamps_path);
  const long long t0 = stamps_us[static_cast<size_t>(std::max(skip, 0))];
  for (auto& f : frames) {
    f.timestamp = static_cast<double>(stamps_us[static_cast<size_t>(f.file_number)] - t0) * 1e-6;
    if (!isFile(f.image_path))
      throw InputError(f.image_path, "image", "an image for every line of " + stamps_path);
  }

  std::string gt_source;
  if (!options.ground_truth.empty()) gt_source = attachGroundTruthFile(frames, options.ground_truth);
  return std::make_unique<RobotCarDataset>("Oxford RobotCar " + dir, camera, std::move(frames),
                                           depthFolders(dir, options), gt_source,
                                           options.undistort, distortion);
}

}  // namespace cnnsvo::io::detail
