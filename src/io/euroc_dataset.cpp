// EuRoC MAV: mav0/cam0/data.csv ("#timestamp [ns],filename"), images mav0/cam0/data/<filename>,
// camera from mav0/cam0/sensor.yaml (or a camera YAML), ground truth
// mav0/state_groundtruth_estimate0/data.csv associated by nearest time.
//
// Note: EuRoC's ground truth is the pose of the body (IMU) frame, T_world_body, not of cam0;
// the frames' T_world_cam_gt carry it unchanged (no body-camera extrinsic is applied). Position
// differences from the camera's are the lever arm (a few cm), and trajectory evaluation with an
// SE3/Sim3 alignment absorbs the constant rotation between body and camera only approximately.
#include <cerrno>
#include <cstdlib>
#include <fstream>
#include <set>
#include <sstream>

#include <yaml-cpp/yaml.h>

#include "cnnsvo/error.hpp"
#include "cnnsvo/io/text_table.hpp"
#include "cnnsvo/io/camera_files.hpp"
#include "datasets_internal.hpp"
#include "yaml_fields.hpp"

namespace cnnsvo::io::detail {

namespace {
// EuRoC sensor.yaml: resolution [w, h], intrinsics [fu, fv, cu, cv], distortion_coefficients
// [k1, k2, p1, p2], camera_model pinhole, distortion_model radial-tangential. The file starts
// with an OpenCV-style '%YAML:1.0' directive that yaml-cpp rejects; it is dropped.
geometry::PinholeCamera loadEurocSensorYaml(const std::string& path) {
  refuseFolder(path, "sensor.yaml", "a readable EuRoC camera sensor file");
  std::ifstream in(path);
  if (!in) throw InputError(path, "sensor.yaml", "a readable EuRoC camera sensor file");
  std::stringstream text;
  std::string line;
  bool first = true;
  while (readTextLine(in, line, path)) {
    if (first && line.rfind("%YAML", 0) == 0) line.clear();
    first = false;
    text << line << '\n';
  }
  YAML::Node root;
  try {
    root = YAML::Load(text.str());
  } catch (const YAML::Exception& e) {
    throw InputError(path + ":" + std::to_string(e.mark.line + 1), "YAML syntax",
                     "valid YAML (" + e.msg + ")");
  }
  if (!root.IsMap()) throw InputError(path, "", "a YAML map with resolution, intrinsics, ...");
  // yaml-cpp keeps both of a repeated key and reads the first: the second was silently lost.
  std::set<std::string> seen;
  for (const auto& kv : root)
    if (kv.first.IsScalar() && !seen.insert(kv.first.Scalar()).second)
      throw InputError(path, kv.first.Scalar(), "one value (the key appears twice)");
  const auto model = requireYamlKey<std::string>(root, path, "camera_model", "pinhole");
  if (model != "pinhole") throw InputError(path, "camera_model", "pinhole, found '" + model + "'");
  const auto res = requireYamlKey<std::vector<int>>(root, path, "resolution", "[width, height]");
  if (res.size() != 2) throw InputError(path, "resolution", "[width, height]");
  const auto k = requireYamlKey<std::vector<double>>(root, path, "intrinsics", "[fu, fv, cu, cv]");
  if (k.size() != 4) throw InputError(path, "intrinsics", "4 numbers [fu, fv, cu, cv]");
  geometry::Distortion d;
  if (root["distortion_model"]) {
    const auto dm = requireYamlKey<std::string>(root, path, "distortion_model", "radial-tangential");
    if (dm != "radial-tangential")
      throw InputError(path, "distortion_model", "radial-tangential, found '" + dm + "'");
    const auto c = requireYamlKey<std::vector<double>>(root, path, "distortion_coefficients",
                                                  "[k1, k2, p1, p2]");
    if (c.size() != 4 && c.size() != 5)
      throw InputError(path, "distortion_coefficients", "4 numbers [k1, k2, p1, p2]");
    d.k1 = c[0];
    d.k2 = c[1];
    d.p1 = c[2];
    d.p2 = c[3];
    if (c.size() == 5) d.k3 = c[4];
  }
  try {
    return geometry::PinholeCamera(res[0], res[1], k[0], k[1], k[2], k[3], d);
  } catch (const std::invalid_argument& e) {
    throw InputError(path, "camera", std::string("valid intrinsics (") + e.what() + ")");
  }
}

std::vector<FrameEntry> readCameraCsv(const std::string& path, const std::string& image_dir) {
  refuseFolder(path, "data.csv", "a readable EuRoC camera list");
  std::ifstream in(path);
  if (!in) throw InputError(path, "data.csv", "a readable EuRoC camera list");
  std::vector<FrameEntry> frames;
  std::string line;
  int line_no = 0;
  while (readTextLine(in, line, path)) {
    ++line_no;
    if (!line.empty() && line.back() == '\r') line.pop_back();
    if (line.empty() || line[0] == '#') continue;
    const std::string where = path + ":" + std::to_string(line_no);
    const auto comma = line.find(',');
    if (comma == std::string::npos) throw InputError(where, "line", "'timestamp_ns,filename'");
    const std::string stamp = line.substr(0, comma);
    std::string file = line.substr(comma + 1);
    while (!file.empty() && file.front() == ' ') file.erase(file.begin());
    errno = 0;
    char* end = nullptr;
    const long long ns = std::strtoll(stamp.c_str(), &end, 10);
    if (stamp.empty() || end != stamp.c_str() + stamp.size() || errno == ERANGE || ns < 0)
      throw InputError(where, "timestamp", "an integer in nanoseconds, found '" + stamp + "'");
    if (file.empty()) throw InputError(where, "filename", "an image file name");
    if (!frames.empty()) requireLaterTime(frames.back().timestamp, static_cast<double>(ns) * 1e-9, where);
    FrameEntry entry;
    entry.file_number = static_cast<int>(frames.size());
    entry.timestamp = static_cast<double>(ns) * 1e-9;  // as readTrajectory's EuRoC reader
    entry.image_path = joinPath(image_dir, file);
    if (!isFile(entry.image_path))
      throw InputError(where, "filename", "an existing image, found '" + file + "'");
    frames.push_back(std::move(entry));
  }
  if (frames.empty()) throw InputError(path, "data.csv", "at least one 'timestamp,filename' line");
  return frames;
}
}  // namespace

std::unique_ptr<Dataset> makeEurocDataset(const std::string& dir, const DatasetOptions& options) {
  // DIR is the sequence folder holding mav0/, or mav0 itself.
  const std::string mav0 = isDirectory(joinPath(dir, "mav0")) ? joinPath(dir, "mav0") : dir;
  const std::string csv = joinPath(mav0, "cam0/data.csv");
  if (!isFile(csv)) throw InputError(csv, "data.csv", "a EuRoC camera list (mav0/cam0/data.csv)");
  std::vector<FrameEntry> frames = readCameraCsv(csv, joinPath(mav0, "cam0/data"));

  auto camera = [&]() {
    if (!options.camera_yaml.empty()) return loadCameraYaml(options.camera_yaml);
    const std::string sensor = joinPath(mav0, "cam0/sensor.yaml");
    if (!isFile(sensor))
      throw InputError(sensor, "sensor.yaml", "a EuRoC camera sensor file (or give a camera YAML)");
    return loadEurocSensorYaml(sensor);
  }();

  std::string gt_path = options.ground_truth;
  const std::string own_gt = joinPath(mav0, "state_groundtruth_estimate0/data.csv");
  if (gt_path.empty() && isFile(own_gt)) gt_path = own_gt;
  std::string gt_source;
  if (!gt_path.empty()) gt_source = attachGroundTruthFile(frames, gt_path);

  skipFrames(frames, options.skip_frames, csv);
  return std::make_unique<ListedDataset>("EuRoC " + dir, std::move(camera), std::move(frames),
                                         depthFolders(dir, options), gt_source, false);
}

}  // namespace cnnsvo::io::detail
