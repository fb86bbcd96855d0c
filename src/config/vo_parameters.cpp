#include "cnnsvo/config/vo_parameters.hpp"

#include <yaml-cpp/yaml.h>

#include <algorithm>
#include <cmath>
#include <functional>
#include <map>
#include <set>
#include <type_traits>
#include <utility>

#include "cnnsvo/error.hpp"

namespace cnnsvo::config {

namespace {

// One setter per YAML key, reading the node as the field's type, and that type in words for
// the error when the node is not one.
struct Setter {
  std::function<void(VoParameters&, const YAML::Node&)> set;
  const char* type = "";
};

template <typename T>
const char* typeInWords() {
  if constexpr (std::is_same_v<T, bool>) return "true or false";
  else if constexpr (std::is_integral_v<T>) return "an integer";
  else if constexpr (std::is_floating_point_v<T>) return "a number";
  else return "a word";
}

template <typename T>
Setter field(T VoParameters::*member) {
  return {[member](VoParameters& p, const YAML::Node& n) { p.*member = n.as<T>(); }, typeInWords<T>()};
}

const std::map<std::string, Setter>& setters() {
  static const std::map<std::string, Setter> s = {
      {"grid_size", field(&VoParameters::grid_size)},
      {"n_pyr_levels", field(&VoParameters::n_pyr_levels)},
      {"fast_threshold", field(&VoParameters::fast_threshold)},
      {"triang_min_corner_score", field(&VoParameters::triang_min_corner_score)},
      {"max_fts", field(&VoParameters::max_fts)},
      {"klt_max_level", field(&VoParameters::klt_max_level)},
      {"klt_min_level", field(&VoParameters::klt_min_level)},
      {"sparse_img_align_iter", field(&VoParameters::sparse_img_align_iter)},
      {"sparse_img_align_plane_patches", field(&VoParameters::sparse_img_align_plane_patches)},
      {"reproj_max_n_kfs", field(&VoParameters::reproj_max_n_kfs)},
      {"reproj_thresh", field(&VoParameters::reproj_thresh)},
      {"subpix_n_iter", field(&VoParameters::subpix_n_iter)},
      {"poseoptim_thresh", field(&VoParameters::poseoptim_thresh)},
      {"poseoptim_num_iter", field(&VoParameters::poseoptim_num_iter)},
      {"structureoptim_max_pts", field(&VoParameters::structureoptim_max_pts)},
      {"structureoptim_num_iter", field(&VoParameters::structureoptim_num_iter)},
      {"quality_min_fts", field(&VoParameters::quality_min_fts)},
      {"quality_max_drop_fts", field(&VoParameters::quality_max_drop_fts)},
      {"min_num_features_kf", field(&VoParameters::min_num_features_kf)},
      {"kfselect_mindist", field(&VoParameters::kfselect_mindist)},
      {"use_motion_model", field(&VoParameters::use_motion_model)},
      {"max_n_kfs", field(&VoParameters::max_n_kfs)},
      {"core_n_kfs", field(&VoParameters::core_n_kfs)},
      {"core_n_kfs_df", field(&VoParameters::core_n_kfs_df)},
      {"loba_num_iter", field(&VoParameters::loba_num_iter)},
      {"loba_thresh", field(&VoParameters::loba_thresh)},
      {"loba_robust_huber_width", field(&VoParameters::loba_robust_huber_width)},
      {"init_min_disparity", field(&VoParameters::init_min_disparity)},
      {"init_min_tracked", field(&VoParameters::init_min_tracked)},
      {"init_min_inliers", field(&VoParameters::init_min_inliers)},
      {"map_scale", field(&VoParameters::map_scale)},
      {"seed_convergence_sigma2_thresh", field(&VoParameters::seed_convergence_sigma2_thresh)},
      {"seed_convergence_relative", field(&VoParameters::seed_convergence_relative)},
      {"seed_convergence_relative_thresh", field(&VoParameters::seed_convergence_relative_thresh)},
      {"seed_max_n_kfs", field(&VoParameters::seed_max_n_kfs)},
  };
  return s;
}

// Keys of rpg_svo / CNN-SVO param files that configure the ROS node, not the odometry.
const std::set<std::string>& ignoredKeys() {
  static const std::set<std::string> s = {
      "sequence_path", "image_folder", "depth_folder", "trace_dir", "trace_name",
      "point_marker_scale", "camera_marker_scale", "frame_marker_scale", "cnn_model",
      "use_imu", "img_imu_delay", "triang_half_patch_size"};
  return s;
}

// Levenshtein distance: the known name nearest a misspelt one.
std::size_t editDistance(const std::string& a, const std::string& b) {
  std::vector<std::size_t> row(b.size() + 1);
  for (std::size_t j = 0; j <= b.size(); ++j) row[j] = j;
  for (std::size_t i = 1; i <= a.size(); ++i) {
    std::size_t diagonal = row[0];
    row[0] = i;
    for (std::size_t j = 1; j <= b.size(); ++j) {
      const std::size_t up = row[j];
      row[j] = std::min({row[j] + 1, row[j - 1] + 1, diagonal + (a[i - 1] != b[j - 1])});
      diagonal = up;
    }
  }
  return row[b.size()];
}

// "a known parameter (did you mean max_fts?)" for a key neither used nor known.
std::string unknownKeyExpectation(const std::string& key) {
  std::string nearest;
  std::size_t best = 3;  // suggest only what a typo or two away
  for (const auto& [name, setter] : setters())
    if (const std::size_t d = editDistance(key, name); d < best) {
      best = d;
      nearest = name;
    }
  return "a known parameter" + (nearest.empty() ? std::string() : " (did you mean " + nearest + "?)");
}

}  // namespace

VoParameters cnnSvoParameters() { return VoParameters{}; }

VoParameters svoParameters() {
  VoParameters p;
  p.n_pyr_levels = 3;
  p.triang_min_corner_score = 20;
  p.max_fts = 120;
  p.sparse_img_align_iter = 30;
  p.reproj_max_n_kfs = 10;
  p.structureoptim_num_iter = 5;
  p.quality_max_drop_fts = 40;
  p.min_num_features_kf = 0;
  p.kfselect_mindist = 0.12;
  p.use_motion_model = false;
  p.max_n_kfs = 10;
  p.core_n_kfs = 3;
  p.loba_num_iter = 0;
  p.init_min_disparity = 50;
  p.init_min_tracked = 50;
  p.seed_convergence_sigma2_thresh = 200;
  p.source = "parameter set svo";
  return p;
}

VoParameters namedParameters(const std::string& name) {
  if (name == "cnnsvo") return cnnSvoParameters();
  if (name == "svo") return svoParameters();
  throw InputError("parameter set", name, "cnnsvo or svo");
}

VoParameters loadVoParameters(const std::string& path, const VoParameters& base,
                              std::vector<std::string>& warnings) {
  YAML::Node root;
  const std::string text = readInputFile(path, "a readable YAML file", kMaxYamlBytes);
  try {
    root = YAML::Load(text);
  } catch (const YAML::Exception& e) {
    throw InputError(path, "YAML", std::string("valid YAML (") + e.what() + ")");
  }
  VoParameters p = base;
  // A later check names the file, and the set under it: the fault may be in either.
  p.source = path + " (over " + base.source + ")";
  if (root.IsNull()) {  // comments only: nothing overridden
    validate(p, path);
    return p;
  }
  if (!root.IsMap()) throw InputError(path, "top level", "a map of parameter names to values");
  std::set<std::string> seen;
  for (const auto& kv : root) {
    std::string key;
    try {
      key = kv.first.as<std::string>();
    } catch (const YAML::Exception&) {
      throw InputError(path, "key " + YAML::Dump(kv.first), "a parameter name");
    }
    if (!seen.insert(key).second) throw InputError(path, key, "one value (the key appears twice)");
    // rpg_svo's and CNN-SVO's keys this system has no use for are named and skipped; anything
    // else is a typo or a file for another program, and silently ignoring it would run with
    // a default the user meant to change.
    if (ignoredKeys().count(key)) {
      warnings.push_back(path + ": " + key + " is not used by this odometry (ignored)");
      continue;
    }
    const auto it = setters().find(key);
    if (it == setters().end()) throw InputError(path, key, unknownKeyExpectation(key));
    try {
      it->second.set(p, kv.second);
    } catch (const YAML::Exception&) {
      throw InputError(path, key, std::string(it->second.type) + ", found '" + YAML::Dump(kv.second) + "'");
    }
  }
  validate(p, path);
  return p;
}

void validate(const VoParameters& p, const std::string& source) {
  const auto require = [&](bool ok, const char* key, const std::string& expected) {
    if (!ok) throw InputError(source, key, expected);
  };
  require(p.grid_size >= 4, "grid_size", "at least 4 px");
  require(p.n_pyr_levels >= 1 && p.n_pyr_levels <= 8, "n_pyr_levels", "1 to 8");
  for (const auto& [value, key] : {std::pair{p.triang_min_corner_score, "triang_min_corner_score"},
                                   {p.reproj_thresh, "reproj_thresh"},
                                   {p.poseoptim_thresh, "poseoptim_thresh"},
                                   {p.kfselect_mindist, "kfselect_mindist"},
                                   {p.loba_thresh, "loba_thresh"},
                                   {p.loba_robust_huber_width, "loba_robust_huber_width"},
                                   {p.init_min_disparity, "init_min_disparity"},
                                   {p.map_scale, "map_scale"},
                                   {p.seed_convergence_sigma2_thresh, "seed_convergence_sigma2_thresh"},
                                   {p.seed_convergence_relative_thresh, "seed_convergence_relative_thresh"}})
    require(std::isfinite(value), key, "a finite number");
  require(p.fast_threshold > 0, "fast_threshold", "positive");
  require(p.triang_min_corner_score >= 0, "triang_min_corner_score", "0 or more");
  require(p.max_fts > 0, "max_fts", "positive");
  // A frame tracks at most max_fts points: fewer allowed than needed fails every frame.
  require(p.quality_min_fts <= p.max_fts, "quality_min_fts", "at most max_fts (a frame tracks no more)");
  // And a keyframe is taken below min_num_features_kf matches: at max_fts or more, every frame.
  require(p.min_num_features_kf < p.max_fts, "min_num_features_kf",
          "below max_fts (else every frame becomes a keyframe)");
  require(p.klt_min_level >= 0 && p.klt_max_level >= p.klt_min_level && p.klt_max_level <= 8,
          "klt_max_level", "klt_min_level <= klt_max_level <= 8");
  // Iteration counts run per frame or keyframe: a billion (a typo's extra digits) hangs the run.
  constexpr int kMaxIterations = 1000;
  for (const auto& [value, key] : {std::pair{p.sparse_img_align_iter, "sparse_img_align_iter"},
                                   {p.subpix_n_iter, "subpix_n_iter"}, {p.poseoptim_num_iter, "poseoptim_num_iter"},
                                   {p.structureoptim_num_iter, "structureoptim_num_iter"},
                                   {p.loba_num_iter, "loba_num_iter"}})
    require(value <= kMaxIterations, key, "at most 1000");
  require(p.sparse_img_align_iter > 0, "sparse_img_align_iter", "positive");
  require(p.reproj_max_n_kfs > 0, "reproj_max_n_kfs", "positive");
  require(p.reproj_thresh > 0, "reproj_thresh", "positive");
  require(p.subpix_n_iter > 0, "subpix_n_iter", "positive");
  require(p.poseoptim_thresh > 0, "poseoptim_thresh", "positive");
  require(p.poseoptim_num_iter > 0, "poseoptim_num_iter", "positive");
  require(p.structureoptim_max_pts >= 0, "structureoptim_max_pts", "0 or more");
  require(p.structureoptim_num_iter >= 0, "structureoptim_num_iter", "0 or more");
  require(p.quality_min_fts >= 0, "quality_min_fts", "0 or more");
  require(p.quality_max_drop_fts >= 0, "quality_max_drop_fts", "0 or more");
  require(p.min_num_features_kf >= 0, "min_num_features_kf", "0 or more");
  require(p.kfselect_mindist > 0, "kfselect_mindist", "positive");
  require(p.max_n_kfs == 0 || p.max_n_kfs > 2, "max_n_kfs", "0 (unlimited) or more than 2");
  require(p.core_n_kfs > 0, "core_n_kfs", "positive");
  require(p.core_n_kfs_df >= 0, "core_n_kfs_df", "0 or more");
  require(p.loba_num_iter >= 0, "loba_num_iter", "0 or more");
  require(p.loba_thresh > 0, "loba_thresh", "positive");
  require(p.loba_robust_huber_width > 0, "loba_robust_huber_width", "positive");
  require(p.init_min_disparity >= 0, "init_min_disparity", "0 or more");
  require(p.init_min_tracked > 0, "init_min_tracked", "positive");
  require(p.init_min_inliers > 0, "init_min_inliers", "positive");
  require(p.map_scale > 0, "map_scale", "positive");
  require(p.seed_convergence_sigma2_thresh > 0, "seed_convergence_sigma2_thresh", "positive");
  require(p.seed_convergence_relative == "none" || p.seed_convergence_relative == "cnn" ||
              p.seed_convergence_relative == "all",
          "seed_convergence_relative", "none, cnn or all (found " + p.seed_convergence_relative + ")");
  require(p.seed_convergence_relative_thresh > 0, "seed_convergence_relative_thresh", "positive");
  require(p.seed_max_n_kfs > 0, "seed_max_n_kfs", "positive");
}

}  // namespace cnnsvo::config
