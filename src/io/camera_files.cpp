#include "cnnsvo/io/camera_files.hpp"

#include <yaml-cpp/yaml.h>

#include <cmath>
#include <cstdlib>
#include <fstream>
#include <set>
#include <optional>
#include <sstream>
#include <vector>

#include "cnnsvo/error.hpp"
#include "cnnsvo/io/text_table.hpp"
#include "yaml_fields.hpp"

namespace cnnsvo::io {

namespace {
using detail::requireYamlKey;

// Each cam_* key once and known: a misspelt distortion key (cam_k1 for cam_d0) would otherwise
// leave the camera undistorted without a word, and of a repeated key one value is silently
// lost. Other keys are the file's own business (rpg_svo's files carry comments and more).
void requireKnownCameraKeys(const YAML::Node& root, const std::string& path) {
  static const std::set<std::string> kKnown = {"cam_model", "cam_width", "cam_height", "cam_fx", "cam_fy",
                                               "cam_cx",    "cam_cy",    "cam_d0",     "cam_d1", "cam_d2",
                                               "cam_d3",    "cam_d4"};
  std::set<std::string> seen;
  for (const auto& entry : root) {
    if (!entry.first.IsScalar()) throw InputError(path, "", "a YAML map with cam_* keys");
    const std::string key = entry.first.as<std::string>();
    if (!seen.insert(key).second) throw InputError(path, key, "each key once (it appears twice)");
    if (key.rfind("cam_", 0) == 0 && !kKnown.count(key)) {
      std::string names;
      for (const auto& k : kKnown) names += (names.empty() ? "" : ", ") + k;
      throw InputError(path, key, "one of the camera keys (" + names + ")");
    }
  }
}

double readOptional(const YAML::Node& root, const std::string& path, const std::string& key) {
  return root[key] ? requireYamlKey<double>(root, path, key, "a number") : 0.0;
}

geometry::PinholeCamera makeCamera(const std::string& path, int w, int h, double fx, double fy,
                                   double cx, double cy, geometry::Distortion d) {
  try {
    return geometry::PinholeCamera(w, h, fx, fy, cx, cy, d);
  } catch (const std::invalid_argument& e) {
    // The camera's message is "field: expected ..."; attach the file.
    const std::string msg = e.what();
    const auto colon = msg.find(": expected ");
    throw InputError(path, msg.substr(0, colon), msg.substr(colon + 11));
  }
}
}  // namespace

geometry::PinholeCamera loadCameraYaml(const std::string& path) {
  YAML::Node root;
  const std::string text = readInputFile(path, "a readable camera YAML file", kMaxYamlBytes);
  try {
    root = YAML::Load(text);
  } catch (const YAML::Exception& e) {
    throw InputError(path + ":" + std::to_string(e.mark.line + 1), "YAML syntax",
                     "valid YAML (" + e.msg + ")");
  }
  if (!root.IsMap()) throw InputError(path, "", "a YAML map with cam_* keys");
  requireKnownCameraKeys(root, path);
  if (root["cam_model"]) {
    const auto model = requireYamlKey<std::string>(root, path, "cam_model", "a camera model name");
    if (model != "Pinhole")
      throw InputError(path, "cam_model", "Pinhole, found '" + model + "'");
  }
  const int w = requireYamlKey<int>(root, path, "cam_width", "an integer width in pixels");
  const int h = requireYamlKey<int>(root, path, "cam_height", "an integer height in pixels");
  const double fx = requireYamlKey<double>(root, path, "cam_fx", "a number");
  const double fy = requireYamlKey<double>(root, path, "cam_fy", "a number");
  const double cx = requireYamlKey<double>(root, path, "cam_cx", "a number");
  const double cy = requireYamlKey<double>(root, path, "cam_cy", "a number");
  geometry::Distortion d;
  d.k1 = readOptional(root, path, "cam_d0");
  d.k2 = readOptional(root, path, "cam_d1");
  d.p1 = readOptional(root, path, "cam_d2");
  d.p2 = readOptional(root, path, "cam_d3");
  d.k3 = readOptional(root, path, "cam_d4");
  return makeCamera(path, w, h, fx, fy, cx, cy, d);
}

geometry::PinholeCamera loadKittiCalib(const std::string& path, int camera_index,
                                       int image_width, int image_height) {
  refuseFolder(path, "", "a readable KITTI calib.txt");
  std::ifstream in(path);
  if (!in) throw InputError(path, "", "a readable KITTI calib.txt");
  const std::string key = "P" + std::to_string(camera_index) + ":";
  std::string line;
  int line_no = 0, found_at = 0;
  std::optional<geometry::PinholeCamera> camera;
  while (readTextLine(in, line, path)) {
    ++line_no;
    std::istringstream s(line);
    std::string name;
    s >> name;
    if (name != key) continue;
    // Two would leave the reader's choice between them unsaid.
    if (camera)
      throw InputError(path + ":" + std::to_string(line_no), key,
                       "one line '" + key + "' (the first is line " + std::to_string(found_at) + ")");
    std::vector<double> p;
    std::string token;
    while (s >> token) {
      char* end = nullptr;
      const double v = std::strtod(token.c_str(), &end);
      // Read as text, so a "nan" or "inf" is named as what it is, not as a short line.
      if (end != token.c_str() + token.size() || !std::isfinite(v))
        throw InputError(path + ":" + std::to_string(line_no), key,
                         "12 finite numbers of a 3x4 projection matrix, found '" + token + "' as number " +
                             std::to_string(p.size() + 1));
      p.push_back(v);
    }
    if (p.size() != 12)
      throw InputError(path + ":" + std::to_string(line_no), key,
                       "12 numbers of a 3x4 projection matrix, found " + std::to_string(p.size()));
    // [fx 0 cx tx; 0 fy cy ty; 0 0 1 tz]: a skew or a third row other than (0 0 1) is no
    // pinhole camera (P2 and P3 of KITTI carry a baseline in the last column only).
    if (p[1] != 0 || p[4] != 0 || p[8] != 0 || p[9] != 0 || p[10] != 1)
      throw InputError(path + ":" + std::to_string(line_no), key,
                       "a pinhole projection [fx 0 cx tx; 0 fy cy ty; 0 0 1 tz] (no skew)");
    if (image_width < 16)
      throw InputError(path, "image width",
                       "at least 16 px (KITTI images are cropped to a multiple of 16), found " +
                           std::to_string(image_width));
    const int width = image_width - image_width % 16;
    camera = makeCamera(path, width, image_height, p[0], p[5], p[2], p[6], {});
    found_at = line_no;
  }
  if (!camera) throw InputError(path, key, "a line '" + key + " <12 numbers>'");
  return *camera;
}

}  // namespace cnnsvo::io
