// A plain folder of images (*.png, *.jpg, *.jpeg, *.pgm, in the natural order of their names:
// frame2 before frame10) with a camera YAML; timestamps from times.txt when present, else
// index * 0.1 s.
#include <algorithm>
#include <cctype>
#include <filesystem>
#include <string_view>

#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "cnnsvo/error.hpp"
#include "cnnsvo/io/image_loading.hpp"
#include "cnnsvo/io/text_table.hpp"
#include "datasets_internal.hpp"

namespace cnnsvo::io::detail {

namespace {
namespace fs = std::filesystem;

constexpr double kDefaultFramePeriod = 0.1;  // seconds, when the folder has no times.txt

bool isImageFile(const fs::path& p) {
  // A hidden file (an editor's or a file manager's ".000031.png") is no frame of the drive.
  if (p.filename().string().rfind('.', 0) == 0) return false;
  std::string ext = p.extension().string();
  std::transform(ext.begin(), ext.end(), ext.begin(),
                 [](unsigned char c) { return static_cast<char>(std::tolower(c)); });
  return ext == ".png" || ext == ".jpg" || ext == ".jpeg" || ext == ".pgm";
}

// Natural order: runs of digits compare as numbers, the rest character by character, so
// unpadded frame numbers (1.png, 2.png, 10.png) keep their order; equal numbers written with
// more leading zeros come after, and the names decide ties.
bool naturalLess(const std::string& a, const std::string& b) {
  const auto digit = [](char c) { return std::isdigit(static_cast<unsigned char>(c)) != 0; };
  size_t i = 0, j = 0;
  while (i < a.size() && j < b.size()) {
    if (digit(a[i]) && digit(b[j])) {
      size_t ie = i, je = j;
      while (ie < a.size() && digit(a[ie])) ++ie;
      while (je < b.size() && digit(b[je])) ++je;
      size_t iz = i, jz = j;  // past the leading zeros
      while (iz + 1 < ie && a[iz] == '0') ++iz;
      while (jz + 1 < je && b[jz] == '0') ++jz;
      const std::string_view na(a.data() + iz, ie - iz), nb(b.data() + jz, je - jz);
      if (na.size() != nb.size()) return na.size() < nb.size();
      if (na != nb) return na < nb;
      if (ie - i != je - j) return ie - i < je - j;
      i = ie;
      j = je;
    } else {
      if (a[i] != b[j]) return a[i] < b[j];
      ++i;
      ++j;
    }
  }
  if ((i < a.size()) != (j < b.size())) return j < b.size();
  return a < b;
}

// Grey files stay grey, colour files give BGR (and their grey version in the frame).
class FolderDataset : public ListedDataset {
 public:
  using ListedDataset::ListedDataset;

 protected:
  cv::Mat loadImage(const FrameEntry& entry) const override {
    const std::string& path = entry.image_path;
    cv::Mat image = decodeImageFile(path, cv::IMREAD_ANYCOLOR);
    if (image.channels() == 4) cv::cvtColor(image, image, cv::COLOR_BGRA2BGR);
    return fitImageToCamera(image, camera(), path);
  }
};
}  // namespace

std::unique_ptr<Dataset> makeFolderDataset(const std::string& dir, const DatasetOptions& options) {
  std::vector<std::string> files;
  std::error_code ec;
  for (const auto& entry : fs::directory_iterator(dir, ec))
    if (entry.is_regular_file(ec) && isImageFile(entry.path())) files.push_back(entry.path().string());
  if (ec) throw InputError(dir, "image folder", "a readable folder");
  if (files.empty())
    throw InputError(dir, "images", "at least one *.png, *.jpg, *.jpeg or *.pgm file");
  std::sort(files.begin(), files.end(), naturalLess);
  auto camera = requireCameraYaml(dir, options, "image folder");

  std::vector<FrameEntry> frames(files.size());
  const std::string times_path = joinPath(dir, "times.txt");
  std::vector<double> times;
  if (isFile(times_path)) {
    times = readTimes(times_path);
    if (times.size() != files.size())
      throw InputError(times_path, "line count",
                       std::to_string(files.size()) + " times (one per image), found " +
                           std::to_string(times.size()));
  }
  for (size_t i = 0; i < files.size(); ++i) {
    frames[i].file_number = static_cast<int>(i);
    frames[i].image_path = files[i];
    frames[i].timestamp = times.empty() ? static_cast<double>(i) * kDefaultFramePeriod : times[i];
  }

  std::string gt_source;
  if (!options.ground_truth.empty()) gt_source = attachGroundTruthFile(frames, options.ground_truth);
  skipFrames(frames, options.skip_frames, dir);
  return std::make_unique<FolderDataset>("image folder " + dir, std::move(camera),
                                         std::move(frames), depthFolders(dir, options),
                                         gt_source, true);
}

}  // namespace cnnsvo::io::detail
