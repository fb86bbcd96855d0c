// cnnsvo-eval: judge a trajectory the way the field does (evo's ATE/RPE, the KITTI devkit's
// segment errors), with a printed table, JSON on stdout (--json) and a top-view plot.
#include <CLI/CLI.hpp>
#include <filesystem>
#include <iostream>

#include "command_line.hpp"
#include "cnnsvo/error.hpp"
#include "cnnsvo/eval/error_plot.hpp"
#include "cnnsvo/eval/plot_file.hpp"
#include "cnnsvo/eval/report.hpp"
#include "cnnsvo/eval/trajectory_plot.hpp"
#include "output_folder.hpp"

using namespace cnnsvo;

namespace {
io::Trajectory load(const std::string& path, const std::string& format, const std::string& times) {
  std::optional<io::TrajectoryFormat> f;
  if (!format.empty()) f = io::parseTrajectoryFormat(format);
  io::Trajectory t = io::readTrajectory(path, f);
  if (!times.empty()) io::attachTimes(t, times);
  return t;
}

std::vector<geometry::Vec3> positions(const std::vector<geometry::SE3>& poses) {
  std::vector<geometry::Vec3> p;
  p.reserve(poses.size());
  for (const auto& T : poses) p.push_back(T.translation());
  return p;
}
}  // namespace

namespace fs = std::filesystem;

int main(int argc, char** argv) {
  CLI::App app{"Evaluate a trajectory against a reference: ATE (Umeyama SE3/Sim3 alignment), "
               "RPE and KITTI segment errors"};
  std::string est_path, ref_path, ref_times, est_times, align = "sim3", plot, error_plot, est_format,
      ref_format, rpe_unit = "frames";
  double max_diff = 0.01;
  std::optional<double> rpe_delta;
  bool segments = false, json = false;
  app.add_option("ESTIMATE", est_path, "estimated trajectory file")->required();
  app.add_option("REFERENCE", ref_path, "reference (ground-truth) trajectory file")->required();
  app.add_option("--ref-times", ref_times, "times file for a KITTI reference (one per line)");
  app.add_option("--est-times", est_times, "times file for a KITTI estimate (one per line)");
  app.add_option("--max-diff", max_diff, "timestamp association tolerance [s]")
      ->capture_default_str();
  app.add_option("--align", align, "se3, sim3 (monocular; default) or none")
      ->capture_default_str();
  app.add_flag("--kitti-segments", segments, "KITTI devkit errors over 100..800 m segments");
  app.add_option("--rpe-delta", rpe_delta, "relative pose error over this delta");
  app.add_option("--rpe-unit", rpe_unit, "unit of --rpe-delta: frames or m")->capture_default_str();
  app.add_flag("--json", json, "print one JSON object on stdout (the table goes to stderr)");
  app.add_option("--plot", plot, "write a top view of estimate vs reference to this PNG");
  app.add_option("--error-plot", error_plot, "write the position error along the path to this PNG");
  const std::string formats = "kitti, kitti-index, kitti-time, tum or euroc (default: detected)";
  app.add_option("--est-format", est_format, formats);
  app.add_option("--ref-format", ref_format, formats);
  if (const auto status = apps::parseCommandLine(app, argc, argv)) return *status;

  try {
    eval::EvaluationOptions options;
    options.max_diff = max_diff;
    options.alignment = eval::parseAlignment(align);
    options.kitti_segments = segments;
    options.rpe_delta = rpe_delta;
    options.rpe_unit = eval::parseDeltaUnit(rpe_unit);
    if (app.get_option("--rpe-unit")->count() > 0 && !rpe_delta)
      throw InputError("--rpe-unit", rpe_unit, "--rpe-delta with it (the unit of that delta)");
    if (!(max_diff >= 0)) throw InputError("--max-diff", std::to_string(max_diff), "a non-negative time");

    // The plots' paths before any work: they are PNG files, and two of them in one file would
    // leave only the second.
    if (!plot.empty()) eval::requirePlotPath(plot, "--plot");
    if (!error_plot.empty()) eval::requirePlotPath(error_plot, "--error-plot");
    const auto same = [](const std::string& a, const std::string& b) {
      return !a.empty() && !b.empty() && fs::weakly_canonical(fs::absolute(a)) == fs::weakly_canonical(fs::absolute(b));
    };
    if (same(plot, error_plot))
      throw InputError("--error-plot", error_plot, "a file other than --plot's");
    const std::vector<apps::NamedInput> inputs{
        {"ESTIMATE", est_path}, {"REFERENCE", ref_path}, {"--est-times", est_times}, {"--ref-times", ref_times}};
    for (const auto& [option, path] : {std::pair{"--plot", plot}, std::pair{"--error-plot", error_plot}})
      if (!path.empty()) apps::requireNotAnInput(path, option, inputs);

    const io::Trajectory est = load(est_path, est_format, est_times);
    const io::Trajectory ref = load(ref_path, ref_format, ref_times);
    const eval::Evaluation e = eval::evaluate(est, ref, options);
    // Pairing by time walks the shorter trajectory (evo): a repeated time there pairs both poses
    // with the same pose of the other; on the longer side only the first of them is paired.
    const bool est_longer = est.size() > ref.size();
    for (const io::Trajectory* t : {&est, &ref})
      if (t->repeated_times > 0 && e.pair.association.method == "timestamp")
        std::cerr << "cnnsvo-eval: warning: " << t->source << ": " << t->repeated_times
                  << " pose(s) with the time of the pose before; "
                  << ((t == &est) == est_longer ? "only the first of each such time is paired\n"
                                                : "each pairs with the same pose as the one before it\n");
    // Few pairs for many poses is mostly a wrong format, times file or tolerance, not a result.
    const size_t poses = std::min(est.size(), ref.size()), pairs = e.pair.association.size();
    if (2 * pairs < poses)
      std::cerr << "cnnsvo-eval: warning: only " << pairs << " of " << est.size() << " estimated poses paired with the "
                << ref.size() << " of the reference (check --est-format / --ref-format, the times files, --max-diff)\n";
    // By frame: an estimate of every frame that stops before the reference does (a run that
    // ended early, a truncated file) scores only its frames, and would pass for a complete run.
    // (A keyframe file, one pose in several frames, ends where its last keyframe was.)
    const auto everyFrame = [](const io::Trajectory& t) {
      return 2 * t.size() > size_t(t.frame_indices.back() - t.frame_indices.front() + 1);
    };
    if (e.pair.association.method == "frame index" && everyFrame(est) &&
        est.frame_indices.back() < ref.frame_indices.back())
      std::cerr << "cnnsvo-eval: warning: " << est.source << " ends at frame " << est.frame_indices.back() << ", "
                << ref.source << " at frame " << ref.frame_indices.back() << ": the frames after "
                << est.frame_indices.back() << " are not scored\n";

    eval::printTable(json ? std::cerr : std::cout, e);
    // The figures first: a plot that cannot be written must not take them with it.
    if (json) {
      nlohmann::json j = eval::toJson(e);
      j["version"] = apps::buildVersion();
      std::cout << j.dump(2) << std::endl;
    }
    // The estimate's legend says how it was aligned; the titles name both files.
    const std::string estimate_label = options.alignment == eval::AlignmentKind::None
                                           ? "estimate (not aligned)"
                                           : "estimate (" + eval::alignmentName(options.alignment) + " aligned)";
    const std::string files =
        fs::path(est_path).filename().string() + " against " + fs::path(ref_path).filename().string();
    if (!plot.empty()) {
      eval::plotTopView(plot,
                        {{"reference", positions(ref.poses), 60, 60, 60},
                         {estimate_label, positions(e.pair.est), 200, 90, 20}},
                        "ATE rmse " + std::to_string(e.ate.rmse) + " m: " + files);
      (json ? std::cerr : std::cout) << "plot written to " << plot << '\n';
    }
    if (!error_plot.empty()) {
      eval::plotErrorAlongPath(error_plot,
                               {eval::errorCurve(e.pair, estimate_label, 200, 90, 20)},
                               "position error, ATE rmse " + std::to_string(e.ate.rmse) + " m: " + files);
      (json ? std::cerr : std::cout) << "error plot written to " << error_plot << '\n';
    }
  } catch (const std::exception& ex) {
    std::cerr << "cnnsvo-eval: error: " << apps::errorMessage(ex) << std::endl;
    return 2;
  }
  return apps::stdoutStatus("cnnsvo-eval", 0);
}
