// TUM RGB-D: rgb.txt ("timestamp filename" lines, '#' comments) with colour images,
// groundtruth.txt (TUM format) associated by nearest timestamp; camera from a YAML file.
// The depth sensor's images (depth.txt) are not read: the depth prior comes from depth maps.
#include <cerrno>
#include <cmath>
#include <cstdlib>
#include <fstream>
#include <sstream>

#include "cnnsvo/error.hpp"
#include "cnnsvo/io/text_table.hpp"
#include "datasets_internal.hpp"

namespace cnnsvo::io::detail {

namespace {
std::vector<FrameEntry> readRgbList(const std::string& dir, const std::string& path) {
  refuseFolder(path, "rgb.txt", "a readable TUM image list");
  std::ifstream in(path);
  if (!in) throw InputError(path, "rgb.txt", "a readable TUM image list");
  std::vector<FrameEntry> frames;
  std::string line;
  int line_no = 0;
  while (readTextLine(in, line, path)) {
    ++line_no;
    const auto hash = line.find('#');
    if (hash != std::string::npos) line.erase(hash);
    std::istringstream fields(line);
    std::string stamp, file, extra;
    if (!(fields >> stamp)) continue;
    const std::string where = path + ":" + std::to_string(line_no);
    if (!(fields >> file) || (fields >> extra))
      throw InputError(where, "line", "'timestamp filename'");
    errno = 0;
    char* end = nullptr;
    const double t = std::strtod(stamp.c_str(), &end);
    if (end != stamp.c_str() + stamp.size() || errno == ERANGE || !std::isfinite(t))
      throw InputError(where, "timestamp", "a number in seconds, found '" + stamp + "'");
    if (!frames.empty()) requireLaterTime(frames.back().timestamp, t, where);
    FrameEntry entry;
    entry.file_number = static_cast<int>(frames.size());
    entry.timestamp = t;
    entry.image_path = joinPath(dir, file);
    if (!isFile(entry.image_path))
      throw InputError(where, "filename", "an existing image, found '" + file + "'");
    frames.push_back(std::move(entry));
  }
  if (frames.empty()) throw InputError(path, "rgb.txt", "at least one 'timestamp filename' line");
  return frames;
}
}  // namespace

std::unique_ptr<Dataset> makeTumDataset(const std::string& dir, const DatasetOptions& options) {
  const std::string list = joinPath(dir, "rgb.txt");
  if (!isFile(list)) throw InputError(list, "rgb.txt", "a TUM RGB-D image list");
  auto camera = requireCameraYaml(dir, options, "TUM RGB-D");
  std::vector<FrameEntry> frames = readRgbList(dir, list);

  std::string gt_path = options.ground_truth;
  if (gt_path.empty() && isFile(joinPath(dir, "groundtruth.txt")))
    gt_path = joinPath(dir, "groundtruth.txt");
  std::string gt_source;
  if (!gt_path.empty()) gt_source = attachGroundTruthFile(frames, gt_path);

  skipFrames(frames, options.skip_frames, list);
  return std::make_unique<ListedDataset>("TUM RGB-D " + dir, std::move(camera), std::move(frames),
                                         depthFolders(dir, options), gt_source, true);
}

}  // namespace cnnsvo::io::detail
