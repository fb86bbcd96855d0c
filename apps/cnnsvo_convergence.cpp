// cnnsvo-convergence: the depth-filter experiment of the paper's Fig. 4 in numbers. Seeds of
// reference keyframes along a drive with ground-truth poses and depth start from the CNN prior
// and from SVO's prior and are updated by the following frames; the table (and --json, --plot)
// gives, per prior, the updates to convergence, the share converged to a wrong depth (> 5 %),
// and the mean error and sigma after each update. --refeed N first feeds the N frames before each
// reference keyframe, oldest first, as the mapper re-feeds its previous keyframes (with CNN-SVO's
// parameters every frame of the rendered drive is a keyframe).
//
// DATASET: a folder with ground-truth poses and depth_gt/ (a drive written by cnnsvo-synth);
// its depth/ folder, where present, is the network's prediction for the CNN prior, otherwise
// the prior is the simulated network (the ground truth degraded as a CNN errs). Without
// DATASET, a drive is rendered in memory.
#include <CLI/CLI.hpp>
#include <algorithm>
#include <cmath>
#include <limits>
#include <cstdio>
#include <filesystem>
#include <iostream>
#include <nlohmann/json.hpp>
#include <sstream>
#include <string>

#include "command_line.hpp"
#include "ground_truth_frame.hpp"
#include "output_folder.hpp"
#include "parameters.hpp"
#include "progress_bar.hpp"
#include "cnnsvo/config/vo_parameters.hpp"
#include "cnnsvo/depth/simulated_depth.hpp"
#include "cnnsvo/error.hpp"
#include "cnnsvo/eval/convergence_plot.hpp"
#include "cnnsvo/eval/plot_file.hpp"
#include "cnnsvo/io/dataset.hpp"
#include "cnnsvo/mapping/convergence_experiment.hpp"
#include "cnnsvo/mapping/mapper.hpp"
#include "cnnsvo/synth/parametric_path.hpp"
#include "cnnsvo/synth/synthetic_drive.hpp"

using namespace cnnsvo;
namespace fs = std::filesystem;

namespace {

struct Options {
  std::string dataset, size = "1241x376", path = "curves", params = "cnnsvo", config, plot;
  int frames = 100, every = 10, updates = 5, refeed = 0;
  bool frames_given = false;  // --frames on a dataset: its first frames only
  double speed = 10.0;
  std::uint32_t seed = 1;
  bool json = false;
  // The simulated network (where no network depth is given): how good the prior must be.
  depth::SimulatedDepthOptions network;
};

// Where the frames come from: a dataset folder or a drive rendered on demand.
struct Source {
  std::string name;
  geometry::PinholeCamera camera = synth::kittiLikeCamera(16, 16);
  int count = 0;
  std::function<mapping::ConvergenceFrame(int)> read;
  std::unique_ptr<io::Dataset> dataset;
  std::unique_ptr<synth::SyntheticDrive> drive;
};

Source openSource(const Options& o) {
  Source s;
  const depth::SimulatedDepthPredictor simulated(o.network);
  if (!o.dataset.empty()) {
    s.dataset = io::openDataset(o.dataset);
    s.name = s.dataset->name();
    s.camera = s.dataset->camera();
    if (o.frames_given && o.frames > int(s.dataset->size()))
      throw InputError("--frames", std::to_string(o.frames),
                       "at most the " + std::to_string(s.dataset->size()) + " frames of " + o.dataset);
    s.count = o.frames_given ? o.frames : int(s.dataset->size());
    const io::Dataset& d = *s.dataset;
    s.read = [&d, simulated, path = o.dataset](int i) {
      const apps::GroundTruthFrame f = apps::readGroundTruthFrame(d, size_t(i), path);
      mapping::ConvergenceFrame c;
      c.image = f.image;
      c.depth_gt = f.depth_gt;
      c.depth_prior = f.depth_prior.empty() ? simulated.degrade(f.depth_gt, i) : f.depth_prior;
      c.T_world_cam = f.T_world_cam;
      return c;
    };
    return s;
  }
  synth::DriveOptions d;
  const cv::Size size = synth::parseImageSize(o.size);
  d.camera = synth::kittiLikeCamera(size.width, size.height);
  synth::PathOptions p;
  p.kind = synth::parsePathKind(o.path);
  p.frames = o.frames;
  p.speed_mps = o.speed;
  d.poses = synth::makeParametricPath(p);
  d.seed = o.seed;
  s.drive = std::make_unique<synth::SyntheticDrive>(d);
  s.name = "synthetic drive (" + o.path + ", " + o.size + ", " + std::to_string(o.frames) + " frames at " +
           std::to_string(int(o.speed)) + " m/s, simulated network)";
  s.camera = d.camera;
  s.count = o.frames;
  const synth::SyntheticDrive& drive = *s.drive;
  s.read = [&drive, simulated](int i) {
    const synth::DriveFrame f = drive.render(i);
    mapping::ConvergenceFrame c;
    c.image = f.image;
    c.depth_gt = f.depth;
    c.depth_prior = simulated.degrade(f.depth, i);
    c.T_world_cam = drive.options().poses[size_t(i)];
    return c;
  };
  return s;
}

nlohmann::json priorJson(const mapping::PriorConvergence& p) {
  // A statistic of no seeds is none (null), not 0: an empty depth bin is no perfect one.
  const auto of = [](int count, double value) { return count > 0 ? nlohmann::json(value) : nlohmann::json(nullptr); };
  nlohmann::json curve = nlohmann::json::array(), error = nlohmann::json::array(),
                 sigma = nlohmann::json::array();
  for (const auto& c : p.curve) {
    curve.push_back({{"updates", c.updates}, {"seeds", c.seeds}, {"mean_abs_error", of(c.seeds, c.mean_abs_error)},
                     {"mean_sigma", of(c.seeds, c.mean_sigma)}});
    error.push_back(of(c.seeds, c.mean_abs_error));
    sigma.push_back(of(c.seeds, c.mean_sigma));
  }
  nlohmann::json by_depth = nlohmann::json::array();
  for (const auto& b : p.by_depth)
    by_depth.push_back({{"min_m", b.min_m},
                        {"max_m", std::isfinite(b.max_m) ? nlohmann::json(b.max_m) : nlohmann::json(nullptr)},
                        {"converged", b.converged},
                        {"wrong_fraction", of(b.converged, b.wrong_fraction)},
                        {"median_error", of(b.converged, b.median_error)},
                        {"median_sigma", of(b.converged, b.median_sigma)}});
  return {{"seeds", p.seeds},
          {"converged", p.converged},
          {"median_updates", of(p.converged, p.median_updates)},
          {"wrong_fraction", of(p.converged, p.wrong_fraction)},
          {"accurate_fraction", of(p.converged, p.accurate_fraction)},
          {"median_converged_error", of(p.converged, p.median_converged_error)},
          {"updates_histogram", p.updates_histogram},
          {"error_curve", error},
          {"sigma_curve", sigma},
          {"curve", curve},
          {"by_depth", by_depth}};
}

// `value` (a fraction, printed as a percentage with `digits`) right-aligned in `width`, or "-"
// where it is a statistic of no seeds.
std::string percentCell(int count, double value, int width, int digits) {
  char text[32];
  if (count > 0) std::snprintf(text, sizeof text, "%*.*f%%", width - 1, digits, 100 * value);
  else std::snprintf(text, sizeof text, "%*s", width, "-");
  return text;
}

void printTable(FILE* out, const mapping::ConvergenceReport& r) {
  std::fprintf(out, "%-9s %6s %9s %11s %11s %11s %11s   converged after k = 1, 2, ... updates\n", "prior",
               "seeds", "converged", "median upd", "wrong >5 %", "within 2 %", "median err");
  std::vector<std::pair<const char*, const mapping::PriorConvergence*>> rows{{"cnn", &r.cnn}, {"svo", &r.svo}};
  if (r.svo_own_test) rows.emplace_back("svo (own)", &*r.svo_own_test);
  for (const auto& [name, p] : rows) {
    char updates[32];
    if (p->converged > 0) std::snprintf(updates, sizeof updates, "%11.1f", p->median_updates);
    else std::snprintf(updates, sizeof updates, "%11s", "-");
    std::fprintf(out, "%-9s %6d %9d %s %s %s %s  ", name, p->seeds, p->converged, updates,
                 percentCell(p->converged, p->wrong_fraction, 11, 1).c_str(),
                 percentCell(p->converged, p->accurate_fraction, 11, 1).c_str(),
                 percentCell(p->converged, p->median_converged_error, 11, 2).c_str());
    for (int n : p->updates_histogram) std::fprintf(out, " %d", n);
    std::fprintf(out, "\n");
  }
  std::fprintf(out, "mean |d - d_true| / d_true and mean sigma / mu after k updates (seeds that reached k):\n");
  std::fprintf(out, "%3s %10s %10s %6s %10s %10s %6s\n", "k", "cnn error", "cnn sigma", "seeds",
               "svo error", "svo sigma", "seeds");
  for (size_t k = 0; k < r.cnn.curve.size(); ++k) {
    const auto &c = r.cnn.curve[k], &s = r.svo.curve[k];
    std::fprintf(out, "%3d %s %s %6d %s %s %6d\n", int(k), percentCell(c.seeds, c.mean_abs_error, 10, 2).c_str(),
                 percentCell(c.seeds, c.mean_sigma, 10, 2).c_str(), c.seeds,
                 percentCell(s.seeds, s.mean_abs_error, 10, 2).c_str(), percentCell(s.seeds, s.mean_sigma, 10, 2).c_str(),
                 s.seeds);
  }
  std::fprintf(out, "converged seeds by true depth: count, wrong > 5 %%, median error, median sigma / mu:\n");
  std::fprintf(out, "%-9s %6s %8s %8s %8s %6s %8s %8s %8s\n", "depth", "cnn", "wrong", "error", "sigma",
               "svo", "wrong", "error", "sigma");
  for (size_t b = 0; b < r.cnn.by_depth.size(); ++b) {
    const auto &c = r.cnn.by_depth[b], &s = r.svo.by_depth[b];
    const std::string range = std::isfinite(c.max_m) ? std::to_string(int(c.min_m)) + "-" + std::to_string(int(c.max_m)) + " m"
                                                     : "> " + std::to_string(int(c.min_m)) + " m";
    std::fprintf(out, "%-9s %6d %s %s %s %6d %s %s %s\n", range.c_str(), c.converged,
                 percentCell(c.converged, c.wrong_fraction, 8, 1).c_str(),
                 percentCell(c.converged, c.median_error, 8, 2).c_str(),
                 percentCell(c.converged, c.median_sigma, 8, 2).c_str(), s.converged,
                 percentCell(s.converged, s.wrong_fraction, 8, 1).c_str(),
                 percentCell(s.converged, s.median_error, 8, 2).c_str(),
                 percentCell(s.converged, s.median_sigma, 8, 2).c_str());
  }
}

eval::ConvergencePlotSeries plotSeries(const std::string& label, const mapping::PriorConvergence& p,
                                       int b, int g, int r) {
  eval::ConvergencePlotSeries s;
  s.label = label;
  s.b = b, s.g = g, s.r = r;
  for (int n : p.updates_histogram) s.converged_share.push_back(p.seeds > 0 ? double(n) / p.seeds : 0.0);
  for (const auto& c : p.curve) {
    const double none = std::numeric_limits<double>::quiet_NaN();  // no seed reached this step
    s.error.push_back(c.seeds > 0 ? c.mean_abs_error : none);
    s.sigma.push_back(c.seeds > 0 ? c.mean_sigma : none);
    s.seeds_at.push_back(c.seeds);
  }
  // The fractions are of the converged seeds; the plot's shares are of all seeds.
  const double converged = p.seeds > 0 ? double(p.converged) / p.seeds : 0.0;
  s.accurate_share = converged * p.accurate_fraction;
  s.wrong_share = converged * p.wrong_fraction;
  s.middle_share = std::max(0.0, converged - s.accurate_share - s.wrong_share);
  return s;
}

std::string number(double v) {
  std::ostringstream text;
  text << v;
  return text.str();
}

int run(const Options& o) {
  const config::VoParameters params = apps::loadParameters(o.params, o.config, "cnnsvo-convergence");
  if (o.frames < 2) throw InputError("--frames", std::to_string(o.frames), "at least 2");
  if (o.every < 1) throw InputError("--every", std::to_string(o.every), "at least 1");
  if (o.updates < 1) throw InputError("--updates", std::to_string(o.updates), "at least 1");
  if (o.refeed < 0) throw InputError("--refeed", std::to_string(o.refeed), "0 or more");
  // A network's errors, not a broken one's: past a log-depth std of 2 (a factor 7 per sigma)
  // or a scale 100 times off, every prior is clipped to the depth range and the experiment
  // measures the clip.
  if (!(o.network.scale >= 0.01 && o.network.scale <= 100))
    throw InputError("--network-scale", number(o.network.scale), "a factor of 0.01 to 100");
  if (!(o.network.lowfreq_sigma >= 0 && o.network.lowfreq_sigma <= 2))
    throw InputError("--network-smooth", number(o.network.lowfreq_sigma), "a log-depth std of 0 to 2");
  if (!(o.network.noise_sigma >= 0 && o.network.noise_sigma <= 2))
    throw InputError("--network-noise", number(o.network.noise_sigma), "a log-depth std of 0 to 2");
  // A plot that cannot be written is found out before the experiment runs, not after.
  if (!o.plot.empty()) {
    eval::requirePlotPath(o.plot, "--plot");
    apps::requireNotAnInput(o.plot, "--plot", {{"--config", o.config}});
    if (!o.dataset.empty()) apps::requireOutsideFolder(o.plot, "--plot", o.dataset, "DATASET");
  }
  const Source source = openSource(o);
  mapping::ConvergenceOptions options;
  options.filter = mapping::mapperOptions(params, mapping::PriorKind::Cnn).filter;
  options.reference_every = o.every;
  options.updates = o.updates;
  options.refeed_keyframes = o.refeed;
  const size_t references = mapping::referenceKeyframes(source.count, options).size();
  apps::ProgressBar progress("reference keyframes", references, "keyframes");
  const mapping::ConvergenceReport report = mapping::runConvergenceExperiment(
      source.camera, source.count, source.read, options, [&](int done, int) { progress.update(size_t(done)); });

  // The convergence tests as the filter applies them: "sigma < mu / 25" or "sigma < z_range / 50".
  const auto testText = [](const mapping::DepthFilterOptions& f, bool relative) {
    return std::string("sigma < ") + (relative ? "mu / " + number(f.relative_threshold)
                                               : "z_range / " + number(f.convergence_threshold));
  };
  const mapping::DepthFilterOptions common = mapping::commonTestOptions(options);
  const bool cnn_relative = common.relative != mapping::RelativeConvergence::None;
  const std::string tests =
      "both priors converged when " + testText(common, cnn_relative) +
      (report.svo_own_test ? " (svo (own): the mapper's test for SVO-prior seeds, " +
                                 testText(options.filter, false) + ")"
                           : "");
  FILE* out = o.json ? stderr : stdout;
  const std::string skipped =
      report.skipped_references > 0
          ? " (" + std::to_string(report.skipped_references) + " left out: no corner with ground-truth depth)"
          : "";
  std::fprintf(out, "cnnsvo-convergence: %s; %d reference keyframes%s, %d previous keyframes re-fed and "
               "%d following frames each; parameters %s; %s\n",
               source.name.c_str(), report.reference_keyframes, skipped.c_str(), o.refeed, o.updates, o.params.c_str(),
               tests.c_str());
  std::fprintf(out, "seeds: those whose 8x8 patch at their level has one true depth (within 2 %%); "
               "the others have no single truth to judge\n");
  std::fprintf(out, "simulated network (where the source has no network depth): scale %g, smooth log-depth "
               "error %g, per-pixel log-depth noise %g\n",
               o.network.scale, o.network.lowfreq_sigma, o.network.noise_sigma);
  printTable(out, report);
  if (!o.plot.empty()) {
    eval::plotConvergence(o.plot, {plotSeries("CNN prior", report.cnn, 40, 140, 230),
                                   plotSeries("SVO prior", report.svo, 200, 110, 30)},
                          "Depth filter convergence: " + std::to_string(report.reference_keyframes) +
                              " reference keyframes" +
                              (o.refeed > 0 ? ", " + std::to_string(o.refeed) + " re-fed keyframes each" : "") +
                              ", true poses",
                          source.name + "; parameters " + o.params + ", both priors converged when " +
                              testText(common, cnn_relative));
    std::fprintf(out, "plot: %s\n", o.plot.c_str());
  }
  if (o.json)
    std::cout << nlohmann::json{{"version", apps::buildVersion()},
                                {"source", source.name},
                                {"parameters", o.params},
                                {"convergence_test",
                                 {{"relative", cnn_relative},
                                  {"threshold", cnn_relative ? common.relative_threshold : common.convergence_threshold}}},
                                {"svo_own_test",
                                 report.svo_own_test
                                     ? nlohmann::json{{"relative", false},
                                                      {"threshold", options.filter.convergence_threshold},
                                                      {"result", priorJson(*report.svo_own_test)}}
                                     : nlohmann::json(nullptr)},
                                {"reference_keyframes", report.reference_keyframes},
                                {"skipped_references", report.skipped_references},
                                {"updates", o.updates},
                                {"refeed_keyframes", o.refeed},
                                {"simulated_network",
                                 {{"scale", o.network.scale},
                                  {"smooth_sigma", o.network.lowfreq_sigma},
                                  {"noise_sigma", o.network.noise_sigma}}},
                                {"cnn", priorJson(report.cnn)},
                                {"svo", priorJson(report.svo)}}
                     .dump()
              << std::endl;
  return 0;
}

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{"Depth-filter convergence with the CNN prior against SVO's prior (the paper's Fig. 4)"};
  Options o;
  auto* dataset_opt = app.add_option("DATASET", o.dataset,
                                     "folder with ground-truth poses and depth_gt/ (cnnsvo-synth); default: a drive "
                                     "rendered in memory");
  auto* frames_option =
      app.add_option("--frames", o.frames, "frames of the rendered drive (default 100); of DATASET: its first N (default: all)");
  // The rendered drive's options: a DATASET brings its own images and path.
  app.add_option("--size", o.size, "image WIDTHxHEIGHT of the rendered drive")->capture_default_str()->excludes(dataset_opt);
  app.add_option("--path", o.path, "rendered drive's path: straight, curves or stop-and-go")
      ->capture_default_str()
      ->excludes(dataset_opt);
  app.add_option("--speed", o.speed, "rendered drive's speed [m/s]")->capture_default_str()->excludes(dataset_opt);
  app.add_option("--seed", o.seed, "rendered drive's scene seed")->capture_default_str()->excludes(dataset_opt);
  app.add_option("--every", o.every, "a reference keyframe every this many frames")->capture_default_str();
  app.add_option("--updates", o.updates, "frames that update each reference keyframe's seeds")
      ->capture_default_str();
  app.add_option("--refeed", o.refeed,
                 "previous keyframes (the frames before each reference) re-fed to its seeds first, "
                 "oldest first, as the mapper does (core_n_kfs_df: 5); 0 = following frames only")
      ->capture_default_str();
  app.add_option("--network-scale", o.network.scale,
                 "simulated network's global scale error (a factor on the true depth)")
      ->capture_default_str();
  app.add_option("--network-smooth", o.network.lowfreq_sigma,
                 "simulated network's smooth log-depth error (std)")
      ->capture_default_str();
  app.add_option("--network-noise", o.network.noise_sigma,
                 "simulated network's per-pixel log-depth noise (std)")
      ->capture_default_str();
  app.add_option("--params", o.params, "parameter set: cnnsvo or svo (convergence threshold 50 / 200)")
      ->capture_default_str();
  app.add_option("--config", o.config, "YAML file of parameters (vo_kitti.yaml names)");
  app.add_option("--plot", o.plot, "write the figure to this PNG");
  app.add_flag("--json", o.json, "one JSON object on stdout, the table on stderr");
  if (const auto status = apps::parseCommandLine(app, argc, argv)) return *status;
  o.frames_given = frames_option->count() > 0;
  try {
    return apps::stdoutStatus("cnnsvo-convergence", run(o));
  } catch (const std::exception& e) {
    apps::closeProgressLine();
    std::cerr << "cnnsvo-convergence: error: " << apps::errorMessage(e) << std::endl;
    return 2;
  }
}
