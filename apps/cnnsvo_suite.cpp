// cnnsvo-suite: the paper's evaluation in its form. Runs a list of sequences x seed priors (cnn,
// svo) x N runs through the system and prints Table II (median keyframe ATE after Sim3
// alignment, X for a failed run), Table IV (the Sim3 scale: how far the map's scale is from
// the truth) and a runtime table, as markdown (and JSON with --json), with a top-view plot per
// sequence.
//
//   cnnsvo-suite [SUITE.yaml] [--runs N] [--out DIR] [--json] [--data-dir DIR] [--cache-dir DIR]
//                [--dry-run]
//
// Without SUITE.yaml the default suite (suites/default.yaml, built into the program) runs:
// synthetic drives along KITTI ground-truth excerpts, one with over-exposed and blank frames.
#include <yaml-cpp/yaml.h>

#include <CLI/CLI.hpp>
#include <algorithm>
#include <filesystem>
#include <fstream>
#include <iomanip>
#include <iostream>
#include <map>
#include <nlohmann/json.hpp>
#include <optional>
#include <regex>
#include <set>
#include <sstream>

#include "command_line.hpp"
#include "interrupt.hpp"
#include "output_folder.hpp"
#include "cnnsvo/config/vo_parameters.hpp"
#include "cnnsvo/depth/monodepth_graph.hpp"
#include "cnnsvo/depth/network_plan.hpp"
#include "cnnsvo/depth/predictor_factory.hpp"
#include "cnnsvo/error.hpp"
#include "cnnsvo/eval/error_plot.hpp"
#include "cnnsvo/eval/trajectory_plot.hpp"
#include "cnnsvo/io/trajectory_io.hpp"
#include "cnnsvo/synth/builtin_drive.hpp"
#include "cnnsvo/synth/image_formation.hpp"
#include "cnnsvo/synth/synthetic_drive.hpp"
#include "default_suite.hpp"
#include "progress_bar.hpp"
#include "size_option.hpp"
#include "system_run.hpp"

using namespace cnnsvo;
namespace fs = std::filesystem;
using json = nlohmann::json;

namespace {

// One sequence of the suite: a synthetic drive (along a KITTI trajectory or a parametric path)
// rendered into the cache, or a dataset on disk.
struct SequenceSpec {
  std::string name;
  std::string trajectory, path;  // synthetic: one of them
  int first = 0, frames = 150;
  std::string faults, size;
  std::uint32_t seed = 1;
  std::string dataset, format, camera, ground_truth, depth_dir;  // a dataset on disk
  std::string depth;  // backend for this sequence (default: the suite's)
};

struct SuiteSpec {
  std::string source;
  int runs = 5;
  std::vector<std::string> priors{"cnn", "svo"};
  std::string depth = "simulated", params = "cnnsvo", config, size = "1241x376", init = "depth";
  std::string weights, net_size = "512x256";
  int net_width = 512, net_height = 256;  // net_size, parsed and checked
  std::optional<std::uint32_t> random_weights;
  bool sync = false;
  double playback_rate = 0;  // > 0: frames paced by their timestamps (cnnsvo --playback-rate)
  std::vector<SequenceSpec> sequences;
};

// The depth backend a sequence runs with: its own, else the suite's.
const std::string& depthOf(const SequenceSpec& seq, const SuiteSpec& suite) {
  return seq.depth.empty() ? suite.depth : seq.depth;
}

template <typename T>
T get(const YAML::Node& node, const std::string& key, const std::string& where, T fallback) {
  if (!node[key]) return fallback;
  try {
    return node[key].as<T>();
  } catch (const YAML::Exception&) {
    throw InputError(where, key, "a value of the right type");
  }
}

// A key the suite does not know is a typo (or a file for another program): an error, where
// ignoring it would run the suite without what the user asked for.
void rejectUnknown(const YAML::Node& node, const std::set<std::string>& known, const std::string& where) {
  std::set<std::string> seen;
  for (const auto& kv : node) {
    std::string key;
    try {
      key = kv.first.as<std::string>();
    } catch (const YAML::Exception&) {
      throw InputError(where, "key " + YAML::Dump(kv.first), "a name");
    }
    // yaml-cpp keeps both of a repeated key and reads the first: the second, the user's last
    // word, was silently lost.
    if (!seen.insert(key).second) throw InputError(where, key, "one value (the key appears twice)");
    if (known.count(key)) continue;
    std::string names;
    for (const auto& k : known) names += (names.empty() ? "" : ", ") + k;
    throw InputError(where, key, "one of the known keys (" + names + ")");
  }
}

// Runs `check` (a parser of a command-line value) and names the suite's key in its error, where
// the parser names the program option it was written for.
template <typename Check>
void renamed(const std::string& source, const std::string& key, const std::string& value, Check check) {
  try {
    check();
  } catch (const InputError& e) {
    throw InputError(source, key + ": " + value, e.expected());
  }
}

bool usesNetwork(const std::string& backend) { return backend == "vulkan" || backend == "cpu"; }

// The network's keys with a network, and only then: weights or random_weights (one of them),
// net_size. Checked before the first run, which would otherwise fail on them
// after earlier sequences' outputs were replaced, or run without what the user asked for.
void requireNetworkKeys(const YAML::Node& root, const SuiteSpec& s) {
  bool network = false;  // a sequence's own depth, else the suite's
  for (const auto& seq : s.sequences) network = network || usesNetwork(depthOf(seq, s));
  if (!network) {
    for (const char* key : {"weights", "random_weights", "net_size"})
      if (root[key]) throw InputError(s.source, key, "depth vulkan or cpu for a sequence (no sequence runs the network)");
    return;
  }
  if (s.weights.empty() == !s.random_weights.has_value())
    throw InputError(s.source, "weights / random_weights", "exactly one of them for depth vulkan or cpu");
}

// The weights file read against the network once, before the first run: a broken file would
// otherwise fail that run after an earlier suite's outputs of its sequence were removed.
void checkWeights(const SuiteSpec& s) {
  if (s.weights.empty()) return;
  if (!std::ifstream(s.weights))
    throw InputError(s.source, "weights: " + s.weights, "a readable weights file (safetensors, from cnnsvo-convert)");
  depth::loadNetworkWeights(s.weights, depth::buildMonodepthResnet50(s.net_width, s.net_height));
}

fs::path resolve(const std::string& file, const fs::path& base) {
  const fs::path p(file);
  std::error_code ec;  // a name too long or a folder not readable: not here, and named later
  return p.is_absolute() || fs::exists(p, ec) ? p : base / p;
}

// A path the suite file names: as given where it exists from the current folder (or is
// absolute), else from the suite file's folder; empty stays empty.
std::string fromSuiteFolder(const std::string& file, const std::string& source) {
  return file.empty() ? file : resolve(file, fs::path(source).parent_path()).string();
}

SequenceSpec parseSequence(const YAML::Node& n, const std::string& where) {
  if (!n.IsMap()) throw InputError(where, "sequences", "a list of maps (name, trajectory | path | dataset, ...)");
  SequenceSpec s;
  s.name = get<std::string>(n, "name", where, "");
  const std::string at = where + ": sequence " + (s.name.empty() ? "?" : s.name);
  if (s.name.empty() || s.name.find_first_of("/\\ ") != std::string::npos)
    throw InputError(at, "name", "a name without spaces or slashes (it names the output files)");
  rejectUnknown(n, {"name", "trajectory", "path", "first", "frames", "faults", "size", "seed", "dataset",
                  "format", "camera", "ground_truth", "depth_dir", "depth"}, at);
  s.trajectory = get<std::string>(n, "trajectory", at, "");
  s.path = get<std::string>(n, "path", at, "");
  s.dataset = fromSuiteFolder(get<std::string>(n, "dataset", at, ""), where);
  if (int(!s.trajectory.empty()) + int(!s.path.empty()) + int(!s.dataset.empty()) != 1)
    throw InputError(at, "trajectory / path / dataset", "exactly one of them");
  // A key the sequence's kind does not read would be ignored without a word (a dataset runs all
  // its frames as they are; a rendered drive has its own camera and truth).
  const auto refuse = [&](std::initializer_list<const char*> keys, const std::string& expected) {
    for (const char* key : keys)
      if (n[key]) throw InputError(at, key, expected);
  };
  if (!s.dataset.empty())
    refuse({"first", "frames", "faults", "size", "seed"}, "a key of a rendered drive (trajectory or path), not of a dataset");
  else
    refuse({"format", "camera", "ground_truth", "depth_dir"}, "a key of a dataset sequence, not of a rendered drive");
  if (!s.path.empty()) refuse({"first"}, "a key of a trajectory drive (a path starts at its beginning)");
  s.first = get<int>(n, "first", at, 0);
  s.frames = get<int>(n, "frames", at, 150);
  if (s.first < 0 || s.frames < 10) throw InputError(at, "first / frames", "first >= 0 and at least 10 frames");
  s.faults = get<std::string>(n, "faults", at, "");
  s.size = get<std::string>(n, "size", at, "");
  s.seed = get<std::uint32_t>(n, "seed", at, 1);
  s.format = get<std::string>(n, "format", at, "");
  s.camera = fromSuiteFolder(get<std::string>(n, "camera", at, ""), where);
  s.ground_truth = fromSuiteFolder(get<std::string>(n, "ground_truth", at, ""), where);
  s.depth_dir = fromSuiteFolder(get<std::string>(n, "depth_dir", at, ""), where);
  s.depth = get<std::string>(n, "depth", at, "");
  // Checked now, not mid-suite, and named as the suite's fields.
  if (!s.path.empty()) {
    try {
      synth::parsePathKind(s.path);
    } catch (const InputError& e) {
      throw InputError(at, "path: " + s.path, e.expected());
    }
  }
  if (!s.size.empty()) synth::parseImageSize(s.size, at + ": size");
  std::vector<synth::ExposureFault> faults;
  renamed(at, "faults", s.faults, [&] { faults = synth::parseFaultSpec(s.faults); });
  for (const synth::ExposureFault& f : faults)
    if (f.last >= s.frames)
      throw InputError(at, "faults: " + s.faults,
                       "frame ranges within the sequence's " + std::to_string(s.frames) + " frames (0-" +
                           std::to_string(s.frames - 1) + ")");
  if (!s.depth.empty()) renamed(at, "depth", s.depth, [&] { depth::parseDepthBackend(s.depth); });
  return s;
}

SuiteSpec parseSuite(const std::string& text, const std::string& source) {
  YAML::Node root;
  try {
    root = YAML::Load(text);
  } catch (const YAML::Exception& e) {
    throw InputError(source, "YAML", std::string("a valid YAML file (") + e.what() + ")");
  }
  if (!root.IsMap()) throw InputError(source, "", "a map with a list of sequences");
  SuiteSpec s;
  s.source = source;
  rejectUnknown(root, {"runs", "priors", "depth", "params", "config", "size", "weights", "random_weights",
                     "net_size", "sync", "playback_rate", "init", "sequences"}, source);
  s.runs = get<int>(root, "runs", source, 5);
  if (s.runs < 1) throw InputError(source, "runs: " + std::to_string(s.runs), "at least 1");
  if (root["priors"]) s.priors = get<std::vector<std::string>>(root, "priors", source, {});
  for (const auto& p : s.priors)
    if (p != "cnn" && p != "svo") throw InputError(source, "priors", "a list of cnn and svo, found " + p);
  if (std::set<std::string>(s.priors.begin(), s.priors.end()).size() != s.priors.size())
    throw InputError(source, "priors", "each prior once (a repeat would pool its runs and overwrite their folders)");
  if (s.priors.empty()) throw InputError(source, "priors", "at least one of cnn, svo");
  s.init = get<std::string>(root, "init", source, s.init);
  renamed(source, "init", s.init, [&] { tracking::parseInitialisation(s.init); });
  if (s.init == "klt" && std::count(s.priors.begin(), s.priors.end(), "cnn"))
    throw InputError(source, "init: klt", "priors [svo] (the CNN prior needs the map at the network's scale, "
                     "which the depth initialisation gives)");
  // SVO without a network asks no depth (as cnnsvo, whose default it is then).
  const bool asks_no_depth = s.init == "klt";
  s.depth = get<std::string>(root, "depth", source, asks_no_depth ? "none" : s.depth);
  renamed(source, "depth", s.depth, [&] { depth::parseDepthBackend(s.depth); });
  s.params = get<std::string>(root, "params", source, s.params);
  renamed(source, "params", s.params, [&] { config::namedParameters(s.params); });
  s.config = fromSuiteFolder(get<std::string>(root, "config", source, ""), source);
  s.size = get<std::string>(root, "size", source, s.size);
  synth::parseImageSize(s.size, source + ": size");
  s.weights = fromSuiteFolder(get<std::string>(root, "weights", source, ""), source);
  if (root["random_weights"]) s.random_weights = get<std::uint32_t>(root, "random_weights", source, 0);
  s.net_size = get<std::string>(root, "net_size", source, s.net_size);
  std::tie(s.net_width, s.net_height) = apps::parseSize(s.net_size, source + ": net_size");
  depth::requireNetworkInputSize(s.net_width, s.net_height, source + ": net_size");
  s.sync = get<bool>(root, "sync", source, false);
  s.playback_rate = get<double>(root, "playback_rate", source, 0.0);
  apps::requirePlaybackRate(s.playback_rate, source, "playback_rate");
  if (!root["sequences"] || !root["sequences"].IsSequence() || root["sequences"].size() == 0)
    throw InputError(source, "sequences", "a non-empty list");
  std::set<std::string> names;
  for (const auto& n : root["sequences"]) {
    s.sequences.push_back(parseSequence(n, source));
    if (!names.insert(s.sequences.back().name).second)
      throw InputError(source, "sequence " + s.sequences.back().name, "a name used once");
    const std::string& depth = depthOf(s.sequences.back(), s);
    if (depth == "none" && !asks_no_depth)
      throw InputError(source, "depth none (sequence " + s.sequences.back().name + ")",
                       "priors [svo] and init klt, which ask no depth");
    if (depth == "files" && s.sequences.back().dataset.empty())
      throw InputError(source, "depth files (sequence " + s.sequences.back().name + ")",
                       "a dataset sequence with depth maps (a rendered drive has ground-truth depth only)");
  }
  requireNetworkKeys(root, s);
  return s;
}

// ", frames at R x their timestamps' pace" when paced.
std::string pacing(const SuiteSpec& s) {
  if (s.playback_rate <= 0) return "";
  std::ostringstream o;
  o << ", frames at " << s.playback_rate << " x their timestamps' pace";
  return o.str();
}

// A sequence's trajectory file as given where it exists from the current folder (or is
// absolute), else from the data folder: resolved once, so every later use reads the same file.
void readTrajectoriesFrom(const fs::path& data_dir, SuiteSpec& suite) {
  for (SequenceSpec& seq : suite.sequences)
    if (!seq.trajectory.empty()) seq.trajectory = resolve(seq.trajectory, data_dir).string();
}

struct Options {
  fs::path out = "cnnsvo-suite-out", cache_dir;
  std::optional<int> runs;
  bool json = false, dry_run = false;
};

// Why the sequence must be skipped (the dataset or trajectory it names is missing), if it must.
std::optional<std::string> missingFile(const SequenceSpec& s) {
  if (!s.dataset.empty() && !fs::exists(s.dataset)) return s.dataset + " not found";
  if (!s.trajectory.empty() && !fs::exists(s.trajectory)) return s.trajectory + " not found (set --data-dir)";
  return std::nullopt;
}

io::DatasetOptions datasetOptions(const SequenceSpec& s) {
  io::DatasetOptions options;
  if (!s.format.empty()) options.format = io::parseDatasetFormat(s.format);
  options.camera_yaml = s.camera;
  options.ground_truth = s.ground_truth;
  options.depth_dir = s.depth_dir;
  return options;
}

// A render of a sequence's drive that Ctrl-C stopped (its reason).
struct RenderInterrupted : std::runtime_error {
  using std::runtime_error::runtime_error;
};

// The sequence's dataset folder and options; empty when a file it needs is missing (`why`).
// `stop_reason` (may be empty) is asked between rendered frames; RenderInterrupted once it answers.
std::optional<std::pair<std::string, io::DatasetOptions>> prepareSequence(const SequenceSpec& s,
                                                                         const SuiteSpec& suite,
                                                                         const Options& o, std::string& why,
                                                                         const std::function<std::string()>& stop_reason) {
  if (const auto missing = missingFile(s)) {
    why = *missing;
    return std::nullopt;
  }
  if (!s.dataset.empty()) return std::pair{s.dataset, datasetOptions(s)};
  synth::BuiltinDriveSpec spec;
  const cv::Size size = synth::parseImageSize(s.size.empty() ? suite.size : s.size, suite.source + ": size");
  spec.width = size.width;
  spec.height = size.height;
  spec.frames = s.frames;
  spec.seed = s.seed;
  spec.faults = s.faults;
  if (!s.trajectory.empty()) {
    spec.trajectory = fs::absolute(s.trajectory).lexically_normal().string();
    spec.first = s.first;
  } else {
    spec.path = synth::parsePathKind(s.path);
  }
  apps::ProgressBar bar("rendering " + s.name + " (first use)", size_t(spec.frames));
  const std::string dir = synth::ensureBuiltinDrive(spec, o.cache_dir.string(), [&](size_t d, size_t) {
    bar.update(d);
    // Ctrl-C stops the render between frames (seconds, not the whole drive).
    if (stop_reason) {
      if (std::string why = stop_reason(); !why.empty()) throw RenderInterrupted(why);
    }
  });
  return std::pair{dir, io::DatasetOptions{}};
}

// One run's figures. X (failed): the map never formed (fewer than 3 keyframes), tracking was
// lost at the end, or lost on more than 20 % of the frames.
struct RunResult {
  std::string sequence, prior;
  int run = 0, frames = 0, keyframes = 0, losses = 0;
  bool failed = false;
  std::string why;
  std::optional<double> ate, scale;
  std::optional<double> ate_se3;  // without scale correction: how metric the network made the map
  double track_ms = 0, inference_ms = 0, seeding_ms = 0, update_ms = 0, ba_ms = 0, wall_s = 0;
  // Where the CNN prior came from is in record.stats: the keyframes the mapper seeded, those
  // seeded from a depth map, those the worker skipped (the network behind) and the predictions
  // that failed; the rest of a CNN run's keyframes took the SVO prior.
  apps::RunRecord record;
};

constexpr const char* kFailureRule =
    "X: the map never formed (< 3 keyframes), tracking was lost at the end, or on more than 20 % of the frames; "
    "n/a: the runs went through, with no ground truth to judge them by";

RunResult judge(apps::RunRecord record, const io::Trajectory* gt) {
  RunResult r;
  r.frames = int(record.reports.size());
  r.keyframes = int(record.keyframes.size());
  r.losses = record.trackingLosses();
  const auto e = apps::evaluateKeyframes(record, gt);
  if (e) {
    r.ate = e->ate.rmse;
    r.scale = e->pair.alignment.scale;
    r.ate_se3 = apps::evaluateKeyframes(record, gt, eval::AlignmentKind::SE3)->ate.rmse;
  }
  if (r.keyframes < 3) r.why = "no map";
  else if (record.reports.back().result == tracking::FrameResult::Failure) r.why = "lost at the end";
  else if (r.losses > 0.2 * r.frames) r.why = "lost on " + std::to_string(r.losses) + " frames";
  r.failed = !r.why.empty();
  const auto& st = record.stats;
  r.track_ms = cnnsvo::median(record.track_ms);
  r.inference_ms = cnnsvo::median(st.inference_ms);
  r.seeding_ms = cnnsvo::median(st.mapper.seeding_ms);
  r.update_ms = cnnsvo::median(st.mapper.update_ms);
  r.ba_ms = cnnsvo::median(st.mapper.ba_ms);
  r.wall_s = record.wall_s;
  r.record = std::move(record);
  return r;
}

// A CNN run's keyframes seeded from the network, and why the others were not.
std::string depthPriorText(const RunResult& r) {
  const pipeline::SystemStats& st = r.record.stats;
  std::string text = "depth map for " + std::to_string(st.depth_maps) + " of " + std::to_string(st.keyframes_seeded) +
                     " keyframes";
  if (st.depth_requests_dropped) text += ", " + std::to_string(st.depth_requests_dropped) + " skipped (depth worker behind)";
  if (st.depth_failures) text += ", " + std::to_string(st.depth_failures) + " failed";
  return text;
}

std::string fixed(double v, int digits) {
  std::ostringstream s;
  s << std::fixed << std::setprecision(digits) << v;
  return s.str();
}

// A table cell over the runs of one sequence and prior: the median over the runs that did not
// fail, "X" when most runs failed, and how many failed when some did.
std::string cell(const std::vector<const RunResult*>& runs, bool scale) {
  std::vector<double> values;
  int failed = 0;
  for (const auto* r : runs) {
    if (r->failed) ++failed;
    else if (scale ? r->scale.has_value() : r->ate.has_value()) values.push_back(scale ? *r->scale : *r->ate);
  }
  if (runs.empty()) return "-";
  if (2 * failed > int(runs.size())) return "X";
  if (values.empty()) return failed ? "X" : "n/a";  // ran, but nothing to judge by (no ground truth)
  std::string text = fixed(cnnsvo::median(values), 3);
  if (failed) text += " (" + std::to_string(failed) + "X)";
  return text;
}

std::vector<geometry::Vec3> positions(const std::vector<geometry::SE3>& poses) {
  std::vector<geometry::Vec3> p;
  for (const auto& T : poses) p.push_back(T.translation());
  return p;
}

// Reads what a sequence's run would read first (the dataset's camera, images and ground truth;
// the trajectory's poses and frame range), so that a broken file stops the suite before its
// first run, and a dry run says so. A missing file is not an error: the sequence is skipped.
void checkSequenceFiles(const SequenceSpec& s, const SuiteSpec& suite) {
  if (missingFile(s)) return;
  if (!s.dataset.empty()) {
    const auto dataset = io::openDataset(s.dataset, datasetOptions(s));
    const depth::DepthBackend backend = depth::parseDepthBackend(depthOf(s, suite));
    if (backend != depth::DepthBackend::None)
      apps::requireDepthFor(backend, "depth", "depth_dir",
                            "depth: vulkan or cpu with weights, or priors: [svo] with init: klt", *dataset,
                            dataset->frame(0));
    // Every frame (image and depth maps) is read as a run would, a dry run's or not: a
    // truncated image at frame 10 of 40 is found now, before the first run, not by it after the
    // suite's earlier tables were replaced.
    // Progress where the reading takes a while (about 20 ms a frame at 1241x376: 2 s a hundred).
    std::optional<apps::ProgressBar> bar;
    if (dataset->size() >= 100) bar.emplace("checking " + s.name + "'s frames", dataset->size());
    for (size_t i = 1; i < dataset->size(); ++i) {
      (void)dataset->frame(i);
      if (bar) bar->update(i + 1);
    }
    apps::closeProgressLine();
  } else if (!s.trajectory.empty()) {
    synth::trajectorySlice(s.trajectory, s.first, s.frames);
  }
}

// The suite's outputs in --out (its tables, each sequence's plots) must not replace one of its
// inputs, and a folder of images as --out would read the plots as frames the next time.
void requireOutputsAreNotInputs(const SuiteSpec& suite, const Options& o) {
  std::vector<apps::NamedInput> inputs{{"SUITE", suite.source}, {"weights", suite.weights}};
  if (!suite.config.empty())
    inputs.push_back({"config", suite.config});
  std::vector<std::string> outputs{"suite.md", "suite.json"};
  for (const auto& seq : suite.sequences) {
    const std::string at = "sequence " + seq.name + "'s ";
    if (!seq.trajectory.empty()) inputs.push_back({at + "trajectory", seq.trajectory});
    inputs.push_back({at + "camera", seq.camera});
    inputs.push_back({at + "ground_truth", seq.ground_truth});
    outputs.insert(outputs.end(), {seq.name + ".png", seq.name + "_errors.png"});
    if (!seq.dataset.empty() && !missingFile(seq) && apps::isImagesFolder(o.out, seq.dataset, datasetOptions(seq)))
      throw InputError("--out", o.out.string(),
                       "a folder other than sequence " + seq.name + "'s images (its plots would be read as frames)");
  }
  apps::requireNoOutputIsAnInput(o.out, outputs, "--out", inputs);
}

// What one suite run has produced so far: the runs' figures, the sequences skipped (a missing
// file) or failed (a file that broke mid-run), the depth prior each sequence used, progress.
struct SuiteState {
  std::vector<RunResult> results;
  std::map<std::string, std::string> skipped, failures, depth_names;
  std::string first_skipped, first_failed;  // in the suite's order (the maps sort by name)
  int done = 0, total = 0;
  // Asked before every frame of every run (Ctrl-C); once it answers, the suite stops, drops the
  // run it cut short and writes the tables of the runs it finished.
  std::function<std::string()> stop_reason;
  std::string interrupted;
};

config::VoParameters suiteParameters(const SuiteSpec& suite) {
  config::VoParameters params = config::namedParameters(suite.params);
  if (suite.config.empty()) return params;
  std::vector<std::string> warnings;
  params = config::loadVoParameters(suite.config, params, warnings);
  for (const auto& w : warnings) std::cerr << "cnnsvo-suite: warning: " << w << '\n';
  return params;
}

// The dry run's plan: every sequence with what it reads, and the number of runs.
void printPlan(const SuiteSpec& suite, int total_runs) {
  for (const auto& seq : suite.sequences) {
    const std::string what =
        !seq.dataset.empty() ? "dataset " + seq.dataset
        : !seq.trajectory.empty() ? seq.trajectory + " from frame " + std::to_string(seq.first)
                                  : "path " + seq.path;
    const bool missing = missingFile(seq).has_value();
    std::cout << seq.name << ": " << what << ", " << (seq.dataset.empty() ? std::to_string(seq.frames) : "all its") << " frames"
              << (seq.faults.empty() ? "" : ", faults " + seq.faults) << ", depth "
              << depthOf(seq, suite) << (missing ? "  [missing: would be skipped]" : "")
              << "\n";
  }
  std::cout << total_runs << " runs\n";
}

// The true positions of a rendered drive's frames under an exposure fault (blank, over-exposed),
// as amber crosses: the top view then shows where each run had to go on without its images.
eval::PlotSeries faultedFrames(const SequenceSpec& seq, const io::Trajectory& gt) {
  eval::PlotSeries faulted{"exposure faults (" + seq.faults + ")", {}, 0, 170, 255, true};
  const auto faults = synth::parseFaultSpec(seq.faults);
  for (size_t i = 0; i < gt.size(); ++i) {
    const long frame = gt.frame_indices.size() == gt.size() ? gt.frame_indices[i] : long(i);
    if (std::any_of(faults.begin(), faults.end(), [&](const auto& f) { return f.covers(int(frame)); }))
      faulted.positions.push_back(gt.poses[i].translation());
  }
  return faulted;
}

// Per sequence, the first run of each prior, Sim3 aligned: a top view with the ground truth, and
// the position errors along the path; frames under an exposure fault are marked.
void plotSequence(const SequenceSpec& seq, const SuiteSpec& suite, const std::vector<RunResult>& results,
                  const io::Trajectory& gt, const Options& o) {
  std::vector<eval::PlotSeries> plot{{"reference", positions(gt.poses), 60, 60, 60}};
  std::vector<eval::ErrorCurve> errors;
  const int colours[2][3] = {{20, 90, 200}, {200, 120, 20}};
  int c = 0;
  for (const auto& prior : suite.priors) {
    const int* rgb = colours[c % 2];
    for (const auto& r : results)
      if (r.sequence == seq.name && r.prior == prior && r.run == 1) {
        if (const auto e = apps::evaluateKeyframes(r.record, &gt)) {
          plot.push_back({prior + " prior, run 1 (Sim3)", positions(e->pair.est), rgb[0], rgb[1], rgb[2]});
          errors.push_back(eval::errorCurve(e->pair, prior + " prior, run 1", rgb[0], rgb[1], rgb[2]));
        }
      }
    ++c;
  }
  if (auto faulted = faultedFrames(seq, gt); !faulted.positions.empty()) plot.push_back(std::move(faulted));
  eval::plotTopView((o.out / (seq.name + ".png")).string(), plot, seq.name + ": keyframes against the truth");
  if (!errors.empty())
    eval::plotErrorAlongPath((o.out / (seq.name + "_errors.png")).string(), errors,
                             seq.name + ": keyframe position error after Sim3 alignment");
}

// A file of the suite's own outputs that could not be written (a full disk, a folder in its
// place): not the sequence's fault, so the suite stops, where a broken sequence would be
// skipped and the disk fill up run by run. Every output is written whole or not at all, so
// the tables last written stay as they were.
struct SuiteOutputError : std::runtime_error {
  explicit SuiteOutputError(const InputError& e)
      : std::runtime_error(apps::errorMessage(e) + " (the suite stopped; the tables last written stay)") {}
};

// A run's trajectories in its own folder, both or neither: a write that fails leaves no
// truncated trajectory for a reader to take for the run's.
void writeRunTrajectories(const RunResult& r, const fs::path& run_dir) {
  try {
    apps::prepareOutputFolder(run_dir, "runs");
    apps::OutputSet files(run_dir, {"keyframes_tum.txt", "frames_kitti.txt"});
    apps::writeTrajectory(files, "keyframes_tum.txt", r.record.keyframeTrajectory(), io::TrajectoryFormat::Tum);
    apps::writeTrajectory(files, "frames_kitti.txt", r.record.frameTrajectory(), io::TrajectoryFormat::Kitti);
    files.commit();
  } catch (const InputError& e) {
    std::error_code ec;
    fs::remove_all(run_dir, ec);  // new: removeEarlierOutputs took an earlier suite's
    throw SuiteOutputError(e);
  }
}

// An earlier suite's outputs of the sequence (its plots, its runs' folders, of either prior):
// removed when this suite reaches the sequence, so that the folder shows no plot or run beside
// tables that say "skipped", "error" or fewer runs. Sequences the suite does not reach (Ctrl-C)
// keep theirs.
void removeEarlierOutputs(const SequenceSpec& seq, const Options& o) {
  std::error_code ec;
  for (const std::string& name : {seq.name + ".png", seq.name + "_errors.png"}) fs::remove(o.out / name, ec);
  const std::string prefix = seq.name + "-";
  const std::regex prior_and_run("(cnn|svo)-[0-9]+");
  for (const auto& entry : fs::directory_iterator(o.out / "runs", ec)) {
    const std::string name = entry.path().filename().string();
    if (name.rfind(prefix, 0) == 0 && std::regex_match(name.substr(prefix.size()), prior_and_run))
      fs::remove_all(entry.path(), ec);
  }
}

// Every prior's runs of one sequence, each run's trajectories under runs/; throws when the
// sequence's files break.
void runSequence(const SequenceSpec& seq, const SuiteSpec& suite, const config::VoParameters& params, int runs,
                 const Options& o, SuiteState& state) {
  removeEarlierOutputs(seq, o);
  std::string why;
  std::optional<std::pair<std::string, io::DatasetOptions>> prepared;
  try {
    prepared = prepareSequence(seq, suite, o, why, state.stop_reason);
  } catch (const RenderInterrupted& e) {
    apps::closeProgressLine();
    state.interrupted = std::string(e.what()) + " while rendering " + seq.name + " (none of its runs made)";
    return;
  }
  if (!prepared) {
    state.skipped[seq.name] = why;
    if (state.first_skipped.empty()) state.first_skipped = seq.name;
    std::cerr << "cnnsvo-suite: " << seq.name << ": skipped: " << why << "\n";
    state.done += int(suite.priors.size()) * runs;
    return;
  }
  const auto dataset = io::openDataset(prepared->first, prepared->second);
  const auto gt = dataset->groundTruth();
  depth::PredictorSpec spec;
  spec.backend = depth::parseDepthBackend(depthOf(seq, suite));
  spec.weights = suite.weights;
  spec.random_seed = suite.random_weights;
  spec.net_width = suite.net_width;
  spec.net_height = suite.net_height;
  for (const auto& prior : suite.priors) {
    for (int k = 1; k <= runs; ++k) {
      pipeline::SystemOptions so;
      so.parameters = params;
      so.prior = mapping::parsePriorKind(prior);
      so.synchronous = suite.sync;
      so.initialisation = tracking::parseInitialisation(suite.init);
      auto predictor = depth::makeDepthPredictor(spec);
      state.depth_names[seq.name] = predictor->describe();
      apps::RunControl control;
      control.playback_rate = suite.playback_rate;
      control.long_wait = [&](const std::string& line) {
        apps::closeProgressLine();
        std::cerr << "cnnsvo-suite: warning: " << seq.name << ": " << line << std::endl;
      };
      control.stop_reason = state.stop_reason;
      apps::RunRecord record = apps::runSystem(*dataset, so, std::move(predictor), control);
      if (record.stopped_by_error) throw std::runtime_error(record.stopped_early);
      if (!record.stopped_early.empty()) {
        state.interrupted = record.stopped_early + " during " + seq.name + " " + prior + " run " +
                            std::to_string(k) + " (that run dropped)";
        return;
      }
      RunResult r = judge(std::move(record), gt ? &*gt : nullptr);
      r.sequence = seq.name;
      r.prior = prior;
      r.run = k;
      writeRunTrajectories(r, o.out / "runs" / (seq.name + "-" + prior + "-" + std::to_string(k)));
      std::cerr << "[" << ++state.done << "/" << state.total << "] " << seq.name << " " << prior << " run " << k << ": "
                << (r.ate ? "ATE " + fixed(*r.ate, 3) + " m, scale " + fixed(*r.scale, 3) : std::string("no ATE"))
                << ", " << r.losses << " frames lost" << (r.failed ? " -> X (" + r.why + ")" : "")
                << (prior == "cnn" ? ", " + depthPriorText(r) : std::string()) << ", " << fixed(r.wall_s, 1) << " s\n";
      state.results.push_back(std::move(r));
    }
  }
  // The runs are done and judged: a plot that cannot be drawn or written loses only itself.
  if (!gt) return;
  try {
    plotSequence(seq, suite, state.results, *gt, o);
  } catch (const std::exception& e) {
    apps::closeProgressLine();
    std::cerr << "cnnsvo-suite: warning: " << seq.name << ": no plot: " << e.what() << "\n";
  }
}

// Tables: markdown on stdout (stderr with --json), JSON in the output folder (and stdout).
// suite.md and suite.json in the output folder; `print`: on stdout too (the end of the suite).
// Saved after every sequence, so that a crash in a later one keeps the tables of those done.
void writeTables(const SuiteSpec& suite, int runs, const SuiteState& state, const Options& o, bool print) {
  const auto& results = state.results;
  const auto& skipped = state.skipped;
  const auto& failures = state.failures;
  const auto& depth_names = state.depth_names;
  auto runsOf = [&](const std::string& seq, const std::string& prior) {
    std::vector<const RunResult*> v;
    for (const auto& r : results)
      if (r.sequence == seq && r.prior == prior) v.push_back(&r);
    return v;
  };
  std::ostringstream md;
  md << "# cnnsvo-suite: " << suite.source << "\n\n" << runs << (runs == 1 ? " run" : " runs") << " per cell, "
     << (suite.sync ? "synchronous" : "threaded") << pacing(suite) << ", parameters " << suite.params << ". " << kFailureRule
     << ".\n\n";
  for (const bool scale : {false, true}) {
    md << (scale ? "## Table IV form: scale of the keyframe trajectory (Sim3 factor applied to the estimate, median; 1 = true scale, under 1: the map is too large)\n\n"
                 : "## Table II form: keyframe ATE rmse [m] after Sim3 alignment (median over runs)\n\n");
    md << "| sequence |";
    for (const auto& p : suite.priors) md << " " << (p == "cnn" ? "CNN prior" : "SVO prior") << " |";
    md << "\n|---|";
    for (size_t i = 0; i < suite.priors.size(); ++i) md << "---|";
    md << "\n";
    for (const auto& seq : suite.sequences) {
      md << "| " << seq.name << " |";
      for (const auto& p : suite.priors)
        md << " " << (skipped.count(seq.name) ? "skipped" : failures.count(seq.name) ? "error" : cell(runsOf(seq.name, p), scale)) << " |";
      md << "\n";
    }
    md << "\n";
  }
  md << "## Runtime (median over runs of each run's median)\n\n"
     << "| prior | tracking ms/frame | depth prior ms/keyframe | seeding ms/keyframe | seed updates ms/non-keyframe | local BA ms | run s |\n"
     << "|---|---|---|---|---|---|---|\n";
  json j = {{"version", apps::buildVersion()}, {"suite", suite.source}, {"runs", runs}, {"mode", suite.sync ? "synchronous" : "threaded"},
            {"playback_rate", suite.playback_rate},
            {"parameters", suite.params}, {"failure_rule", kFailureRule}, {"results", json::array()},
            {"skipped", skipped}, {"errors", failures}, {"depth_priors", depth_names},
            {"interrupted", state.interrupted.empty() ? json(nullptr) : json(state.interrupted)}};
  for (const auto& p : suite.priors) {
    std::vector<double> t, inf, seed, upd, ba, wall;
    for (const auto& r : results)
      if (r.prior == p) {
        t.push_back(r.track_ms);
        inf.push_back(r.inference_ms);
        seed.push_back(r.seeding_ms);
        upd.push_back(r.update_ms);
        ba.push_back(r.ba_ms);
        wall.push_back(r.wall_s);
      }
    // A run without samples (no non-keyframe frame, no BA) has 0 there: left out, "-" if none.
    auto cellOf = [](std::vector<double> v, int digits) {
      v.erase(std::remove(v.begin(), v.end(), 0.0), v.end());
      return v.empty() ? std::string("-") : fixed(cnnsvo::median(v), digits);
    };
    md << "| " << p << " | " << cellOf(t, 1) << " | " << cellOf(inf, 1) << " | " << cellOf(seed, 1) << " | "
       << cellOf(upd, 2) << " | " << cellOf(ba, 1) << " | " << cellOf(wall, 1) << " |\n";
  }
  md << "\nDepth prior ms/keyframe: per depth map computed (an SVO-prior run computes only those of "
        "its first map and of depth-prior recoveries).\n";
  if (!state.interrupted.empty())
    md << "\n**Interrupted** (" << state.interrupted << "): the tables hold the runs finished before.\n";
  // The CNN column measures the network's prior only as far as the keyframes got it.
  int seeded = 0, from_depth = 0, skipped_depth = 0, failed_depth = 0;
  for (const auto& r : results)
    if (r.prior == "cnn") {
      seeded += r.record.stats.keyframes_seeded;
      from_depth += r.record.stats.depth_maps;
      skipped_depth += r.record.stats.depth_requests_dropped;
      failed_depth += r.record.stats.depth_failures;
    }
  if (seeded > 0)
    md << "\nCNN prior runs: " << from_depth << " of " << seeded << " keyframes seeded from a depth map ("
       << skipped_depth << " skipped while the depth worker was behind, " << failed_depth
       << " failed predictions; those took the SVO prior).\n";
  // One line when every sequence has the same prior source, else one entry per sequence.
  const bool one_source = std::all_of(depth_names.begin(), depth_names.end(),
                                      [&](const auto& entry) { return entry.second == depth_names.begin()->second; });
  if (one_source && !depth_names.empty()) {
    md << "\nDepth prior of every sequence: " << depth_names.begin()->second << "\n";
  } else {
    md << "\nDepth prior per sequence: ";
    for (auto it = depth_names.begin(); it != depth_names.end(); ++it)
      md << (it == depth_names.begin() ? "" : "; ") << it->first << ": " << it->second;
    md << "\n";
  }
  for (const auto& r : results)
    j["results"].push_back({{"sequence", r.sequence}, {"prior", r.prior}, {"run", r.run}, {"frames", r.frames},
                            {"keyframes", r.keyframes}, {"tracking_losses", r.losses}, {"failed", r.failed},
                            {"why", r.why}, {"keyframe_ate_rmse", r.ate ? json(*r.ate) : json(nullptr)},
                            {"keyframe_ate_rmse_se3", r.ate_se3 ? json(*r.ate_se3) : json(nullptr)},
                            {"scale", r.scale ? json(*r.scale) : json(nullptr)},
                            {"tracking_ms_median", r.track_ms}, {"inference_ms_median", r.inference_ms},
                            {"seeding_ms_median", r.seeding_ms}, {"seed_update_ms_median", r.update_ms},
                            {"local_ba_ms_median", r.ba_ms}, {"wall_s", r.wall_s},
                            {"keyframes_seeded", r.record.stats.keyframes_seeded},
                            {"keyframes_with_depth_map", r.record.stats.depth_maps},
                            {"depth_requests_skipped", r.record.stats.depth_requests_dropped},
                            {"depth_failures", r.record.stats.depth_failures}});
  try {  // both tables or neither, so that suite.md and suite.json always agree
    apps::OutputSet tables(o.out, {"suite.md", "suite.json"});
    tables.write("suite.md", [&](const fs::path& path) { apps::writeTextFile(path, md.str()); });
    tables.write("suite.json", [&](const fs::path& path) { apps::writeTextFile(path, j.dump(2) + '\n'); });
    tables.commit();
  } catch (const InputError& e) {
    throw SuiteOutputError(e);
  }
  if (!print) return;
  (o.json ? std::cerr : std::cout) << md.str();
  if (o.json) std::cout << j.dump() << std::endl;
}

int runSuite(const SuiteSpec& suite, const Options& o) {
  const int runs = o.runs.value_or(suite.runs);
  if (runs < 1) throw InputError("--runs", std::to_string(runs), "at least 1");
  const config::VoParameters params = suiteParameters(suite);
  SuiteState state;
  state.total = int(suite.sequences.size() * suite.priors.size()) * runs;
  for (const auto& seq : suite.sequences) checkSequenceFiles(seq, suite);
  checkWeights(suite);
  requireOutputsAreNotInputs(suite, o);
  // A suite that would run nothing at all (a wrong --data-dir, say) is an error before it
  // touches --out: an earlier suite's tables, plots and runs there stay as they were.
  const auto& sequences = suite.sequences;
  if (!sequences.empty() && std::all_of(sequences.begin(), sequences.end(), [&](const SequenceSpec& seq) {
        return missingFile(seq).has_value();
      })) {
    if (o.dry_run) printPlan(suite, state.total);
    std::cerr << "cnnsvo-suite: error: every sequence would be skipped for a missing file, the first: "
              << sequences.front().name << ": " << *missingFile(sequences.front()) << " (nothing run, "
              << (o.dry_run ? "a dry run" : o.out.string() + " left as it was") << ")" << std::endl;
    return 2;
  }
  if (!o.dry_run) apps::prepareOutputFolder(o.out, "--out");
  std::cerr << "cnnsvo-suite: " << suite.source << ": " << suite.sequences.size() << " sequences x "
            << suite.priors.size() << " priors x " << runs << (runs == 1 ? " run, " : " runs, ")
            << (suite.sync ? "synchronous" : "threaded") << pacing(suite) << ", parameters " << suite.params << "\n";
  if (o.dry_run) {  // the plan, with every file checked, and nothing run
    printPlan(suite, state.total);
    return 0;
  }
  const apps::InterruptRequest interrupt;
  bool acknowledged = false;  // asked on this thread only (between frames and rendered frames)
  state.stop_reason = [&] {
    if (!interrupt.requested()) return std::string();
    if (!acknowledged) {
      acknowledged = true;
      apps::closeProgressLine();
      std::cerr << "cnnsvo-suite: " << interrupt.signalName()
                << ": stopping and writing the tables of the finished runs (again to quit at once)" << std::endl;
    }
    return "interrupted by " + interrupt.signalName();
  };
  for (const auto& seq : suite.sequences) {
    if (!state.interrupted.empty()) break;
    // A sequence whose files break mid-run (a corrupt image) is reported and the suite goes on,
    // so that the other sequences' results reach the tables.
    const int done_before = state.done;
    try {
      runSequence(seq, suite, params, runs, o, state);
    } catch (const SuiteOutputError&) {
      throw;
    } catch (const std::exception& e) {
      apps::closeProgressLine();
      state.failures[seq.name] = e.what();
      if (state.first_failed.empty()) state.first_failed = seq.name;
      std::cerr << "cnnsvo-suite: error: " << seq.name << ": " << e.what() << " (the suite goes on)\n";
      auto& results = state.results;
      results.erase(std::remove_if(results.begin(), results.end(),
                                   [&](const RunResult& r) { return r.sequence == seq.name; }),
                    results.end());
      state.done = done_before + int(suite.priors.size()) * runs;
    }
    writeTables(suite, runs, state, o, false);
  }
  writeTables(suite, runs, state, o, true);
  std::cerr << "cnnsvo-suite: wrote " << (o.out / "suite.md").string()
            << ", suite.json, runs/, and the plots of each sequence with ground truth\n";
  // As cnnsvo: runs whose predictions failed went on with the SVO prior, so their CNN cells do
  // not measure the network's; the tables are written, and this is said however the suite ends.
  const auto hadFailures = [](const RunResult& r) { return r.record.stats.depth_failures > 0; };
  const auto failed_depth = std::find_if(state.results.begin(), state.results.end(), hadFailures);
  const bool depth_failed = failed_depth != state.results.end();
  if (depth_failed) {
    const auto runs_with_failures = std::count_if(state.results.begin(), state.results.end(), hadFailures);
    std::cerr << "cnnsvo-suite: error: depth predictions failed in " << runs_with_failures
              << " run(s) (those keyframes took the SVO prior), the first: " << failed_depth->sequence << " "
              << failed_depth->prior << " run " << failed_depth->run << ": "
              << failed_depth->record.stats.first_depth_failure
              << std::endl;
  }
  if (!state.interrupted.empty()) {
    std::cerr << "cnnsvo-suite: " << state.interrupted << "; the tables hold the runs finished before" << std::endl;
    return interrupt.exitStatus();
  }
  if (!state.failures.empty()) {
    std::cerr << "cnnsvo-suite: error: " << state.failures.size() << " sequence(s) failed, the first: "
              << state.first_failed << ": " << state.failures.at(state.first_failed) << std::endl;
    return 2;
  }
  // Skipping a sequence whose files are elsewhere lets one suite serve machines with different
  // data; a suite that ran nothing at all (a wrong --data-dir, say) is an error.
  if (!state.skipped.empty()) {
    const bool all = state.skipped.size() == suite.sequences.size();
    std::cerr << "cnnsvo-suite: " << (all ? "error: every sequence" : "warning: " + std::to_string(state.skipped.size()) +
                                                                          " of " + std::to_string(suite.sequences.size()) +
                                                                          " sequences")
              << " skipped for a missing file, the first: " << state.first_skipped << ": "
              << state.skipped.at(state.first_skipped) << std::endl;
    if (all) return 2;
  }
  return depth_failed ? 2 : 0;
}
}  // namespace

int main(int argc, char** argv) {
  CLI::App app{"The paper's evaluation: sequences x priors x runs, Table II / IV and runtime"};
  std::string suite_file, out = "cnnsvo-suite-out", data_dir = CNNSVO_DEFAULT_DATA_DIR, cache_dir;
  int runs = 0;
  Options o;
  app.add_option("SUITE", suite_file, "suite YAML (default: the built-in suite, suites/default.yaml)");
  auto* runs_opt = app.add_option("--runs", runs, "runs per sequence and prior (default: the suite's, 5)");
  double playback_rate = 0;
  auto* rate_opt = app.add_option("--playback-rate", playback_rate,
                                  "pace the frames at this factor of their timestamps (1: as the camera "
                                  "took them); 0: as fast as possible (default: the suite's, 0)");
  app.add_option("--out", out, "output folder")->capture_default_str();
  app.add_flag("--json", o.json, "print the results as one JSON object on stdout (tables on stderr)");
  app.add_option("--data-dir", data_dir, "where the suite's relative trajectory files are")->capture_default_str();
  app.add_flag("--dry-run", o.dry_run, "check the suite and its files, print the plan, run nothing");
  app.add_option("--cache-dir", cache_dir, "cache of rendered drives (default: " + synth::defaultCacheRoot() + ")");
  if (const auto status = apps::parseCommandLine(app, argc, argv)) return *status;
  try {
    SuiteSpec suite;
    if (suite_file.empty()) {
      suite = parseSuite(apps::kDefaultSuiteYaml, "suites/default.yaml (built in)");
    } else {
      suite = parseSuite(readInputFile(suite_file, "a readable suite YAML file", kMaxYamlBytes), suite_file);
    }
    if (*runs_opt) o.runs = runs;
    if (*rate_opt) {
      apps::requirePlaybackRateOption(playback_rate);
      suite.playback_rate = playback_rate;
    }
    o.out = out;
    readTrajectoriesFrom(data_dir, suite);
    o.cache_dir = cache_dir.empty() ? synth::defaultCacheRoot() : cache_dir;
    return apps::stdoutStatus("cnnsvo-suite", runSuite(suite, o));
  } catch (const std::exception& e) {
    apps::closeProgressLine();
    std::cerr << "cnnsvo-suite: error: " << apps::errorMessage(e) << std::endl;
    return 2;
  }
}
