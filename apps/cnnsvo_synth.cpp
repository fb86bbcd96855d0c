// cnnsvo-synth: renders a synthetic drive (exact poses and per-pixel depth) into a KITTI
// odometry folder, or with --bench measures the render speed.
#include <CLI/CLI.hpp>
#include <algorithm>
#include <chrono>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <iostream>

#include "command_line.hpp"
#include "cnnsvo/error.hpp"
#include "cnnsvo/statistics.hpp"
#include "cnnsvo/synth/parametric_path.hpp"
#include "cnnsvo/synth/sequence_writer.hpp"
#include "interrupt.hpp"
#include "progress_bar.hpp"

using namespace cnnsvo;

namespace {
std::string cpuName() {
  std::ifstream in("/proc/cpuinfo");
  for (std::string line; std::getline(in, line);)
    if (line.rfind("model name", 0) == 0) return line.substr(line.find(':') + 2);
  return "unknown CPU";
}

// Table on stdout, or with --json one JSON object on stdout and the table on stderr (DESIGN.md).
void bench(const synth::SyntheticDrive& drive, int frames, bool json) {
  std::vector<double> ms;
  for (int i = 0; i < frames; ++i) {
    const auto t0 = std::chrono::steady_clock::now();
    const synth::DriveFrame f = drive.render(i % int(drive.size()));
    ms.push_back(
        std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count());
  }
  std::vector<double> sorted = ms;
  std::sort(sorted.begin(), sorted.end());
  const double median = cnnsvo::median(ms);  // the one definition (two middle values for an even count)
  const auto& o = drive.options();
  const std::string size =
      std::to_string(o.camera.width()) + "x" + std::to_string(o.camera.height());
  const std::string ssaa =
      std::to_string(o.render.supersampling) + "x" + std::to_string(o.render.supersampling);
  FILE* table = json ? stderr : stdout;
  std::fprintf(table, "cnnsvo-synth --bench on %s, one thread\n", cpuName().c_str());
  std::fprintf(table, "%-10s %-6s %-7s %-10s %-10s %-10s %-9s\n", "size", "ssaa", "frames",
               "median_ms", "min_ms", "max_ms", "frames/s");
  std::fprintf(table, "%-10s %-6s %-7d %-10.1f %-10.1f %-10.1f %-9.2f\n", size.c_str(),
               ssaa.c_str(), frames, median, sorted.front(), sorted.back(), 1000.0 / median);
  std::fprintf(table,
               "(%zu surfaces in the scene; per frame: ray casting, texture, image formation)\n",
               drive.scene().surfaces.size());
  if (json)
    std::cout << nlohmann::json{{"version", apps::buildVersion()},
                                {"machine", cpuName()},
                                {"threads", 1},
                                {"size", size},
                                {"supersampling", ssaa},
                                {"frames", frames},
                                {"median_ms", median},
                                {"min_ms", sorted.front()},
                                {"max_ms", sorted.back()},
                                {"frames_per_s", 1000.0 / median}}
                     .dump()
              << std::endl;
}

// `out` as an absolute path without a trailing slash ("d/" names d itself: the link, not its target).
std::filesystem::path outPath(const std::string& out) {
  const std::filesystem::path p = std::filesystem::absolute(out).lexically_normal();
  return p.has_filename() ? p : p.parent_path();
}

// A sequence is written into a new or empty folder: over an earlier one it would replace some
// files and leave others (a longer drive's images beyond the new one's count), a folder that
// neither run wrote and no reader accepts.
void requireNoSequenceIn(const std::string& out) {
  std::error_code ec;
  // A link to nothing (or a loop of links) in the path is no folder to write into: the write
  // failed, and the removal of the failed write took the user's link with it.
  for (std::filesystem::path p = outPath(out); !p.empty(); p = p.parent_path()) {
    if (std::filesystem::is_symlink(std::filesystem::symlink_status(p, ec)) && !std::filesystem::exists(p, ec))
      throw InputError("--out", out, "a folder (" + p.string() + " is a symbolic link to nothing, or a loop of links)");
    if (p == p.parent_path()) break;
  }
  if (!std::filesystem::exists(out, ec)) return;
  if (!std::filesystem::is_directory(out, ec)) throw InputError("--out", out, "a folder (it is an existing file)");
  if (!std::filesystem::is_empty(out, ec))
    throw InputError("--out", out, "a new or empty folder (it holds files; remove them or choose another folder)");
}

// The outermost folder of `out` that does not exist yet (empty: out exists): the writer creates
// it and everything below, so that is what a failed write removes. A link counts as existing,
// whatever it points to: it is never the writer's to remove.
std::filesystem::path firstMissingFolder(const std::string& out) {
  std::error_code ec;
  std::filesystem::path missing;
  for (std::filesystem::path p = outPath(out); !p.empty() && !std::filesystem::exists(std::filesystem::symlink_status(p, ec));
       p = p.parent_path()) {
    missing = p;
    if (p == p.parent_path()) break;
  }
  return missing;
}

// A sequence that failed part-way (a full disk, an unwritable file) is no sequence: what it
// wrote is removed, the folders it created included, so that the disk is as it was (DIR new
// or empty) and a retry is not refused.
void removePartialSequence(const std::string& out, const std::filesystem::path& created) {
  std::error_code ec;
  if (!created.empty()) {
    std::filesystem::remove_all(created, ec);
  } else {
    for (const auto& entry : std::filesystem::directory_iterator(out, ec)) std::filesystem::remove_all(entry.path(), ec);
  }
}
}  // namespace

int main(int argc, char** argv) {
  CLI::App app{"Render a synthetic driving sequence with exact poses and depth (KITTI layout)"};
  std::string out, trajectory, path = "curves", size = "1241x376", faults;
  int first = 0, frames = 300, bench_frames = 10, ssaa = 2;
  std::uint32_t seed = 1;
  double noise = 2.0, vignetting = 0.3;
  bool run_bench = false, json = false;
  app.add_option("--out", out, "output folder (KITTI odometry sequence layout)");
  auto* trajectory_option = app.add_option("--trajectory", trajectory,
                                           "KITTI poses file to drive along (instead of --path)");
  app.add_option("--first", first, "first frame taken from --trajectory (0-based)")
      ->capture_default_str()
      ->needs(trajectory_option);
  app.add_option("--path", path, "parametric path: straight, curves or stop-and-go")
      ->capture_default_str()
      ->excludes(trajectory_option);
  app.add_option("--frames", frames, "number of frames")->capture_default_str();
  app.add_option("--seed", seed, "scene layout and noise seed")->capture_default_str();
  app.add_option("--size", size, "image size WxH; camera fx = fy = 718.856, cx = W/2, cy = H/2")
      ->capture_default_str();
  app.add_option("--faults", faults,
                 "exposure faults, e.g. blank:100-110,overexpose:150-170:gain=4,gamma:60-70:0.5");
  app.add_option("--noise", noise, "sensor noise sigma [grey levels]")->capture_default_str();
  app.add_option("--vignetting", vignetting, "vignetting strength (1 = full cos^4)")
      ->capture_default_str();
  app.add_option("--supersampling", ssaa, "rays per pixel side")->capture_default_str();
  app.add_flag("--bench", run_bench, "measure the render speed instead of writing a sequence");
  app.add_flag("--json", json, "with --bench: one JSON object on stdout, the table on stderr");
  auto* bench_frames_option = app.add_option("--bench-frames", bench_frames, "frames rendered by --bench")
      ->capture_default_str();
  if (const auto status = apps::parseCommandLine(app, argc, argv)) return *status;

  try {
    const cv::Size wh = synth::parseImageSize(size);
    if (out.empty() && !run_bench) throw InputError("--out", "", "an output folder (or --bench)");
    // --bench's options without it are refused rather than ignored.
    if (json && !run_bench) throw InputError("--json", "without --bench", "--bench (a sequence has no JSON)");
    if (bench_frames_option->count() > 0 && !run_bench)
      throw InputError("--bench-frames", std::to_string(bench_frames) + " without --bench", "--bench");
    if (!run_bench) requireNoSequenceIn(out);
    if (frames < 1) throw InputError("--frames", std::to_string(frames), "at least 1 frame");
    if (ssaa < 1 || ssaa > 8) throw InputError("--supersampling", std::to_string(ssaa), "1 to 8 rays per pixel side");
    if (!(noise >= 0 && noise <= 255)) throw InputError("--noise", std::to_string(noise), "a sigma of 0 to 255 grey levels");
    if (!(vignetting >= 0 && vignetting <= 1))
      throw InputError("--vignetting", std::to_string(vignetting), "0..1");
    synth::DriveOptions o;
    o.camera = synth::kittiLikeCamera(wh.width, wh.height);
    o.seed = seed;
    o.render.supersampling = ssaa;
    o.formation.noise_sigma = noise;
    o.formation.vignetting = vignetting;
    o.formation.faults = synth::parseFaultSpec(faults);
    if (!trajectory.empty()) {
      o.poses = synth::trajectorySlice(trajectory, first, frames);
      o.path_description = "kitti " + trajectory + " frames " + std::to_string(first) + "-" +
                           std::to_string(first + frames - 1);
    } else {
      synth::PathOptions p;
      p.kind = synth::parsePathKind(path);
      p.frames = run_bench ? std::max(frames, bench_frames) : frames;
      p.rate_hz = o.rate_hz;
      o.poses = synth::makeParametricPath(p);
      o.path_description = path;
    }
    const synth::SyntheticDrive drive(o);
    if (run_bench) {
      if (bench_frames < 1)
        throw InputError("--bench-frames", std::to_string(bench_frames), "at least 1");
      bench(drive, bench_frames, json);
      return apps::stdoutStatus("cnnsvo-synth", 0);
    }
    std::cerr << "cnnsvo-synth: " << drive.size() << " frames " << size << " into " << out << " ("
              << drive.scene().surfaces.size() << " surfaces)\n";
    apps::ProgressBar bar("rendering", drive.size());
    const std::filesystem::path created = firstMissingFolder(out);
    // Ctrl-C or SIGTERM stops after the frame in hand, and the partial sequence goes as after a
    // failed write: killed outright, the run left times.txt and poses.txt for every frame beside
    // the few images written, and a retry into the folder was refused.
    const apps::InterruptRequest interrupt;
    struct Interrupted {};
    try {
      synth::writeKittiSequence(out, drive, [&](size_t done, size_t) {
        bar.update(done);
        if (interrupt.requested()) throw Interrupted{};
      }, apps::buildVersion());
    } catch (const Interrupted&) {
      apps::closeProgressLine();
      removePartialSequence(out, created);
      std::cerr << "cnnsvo-synth: interrupted by " << interrupt.signalName() << " (the partial sequence in " << out
                << " was removed)" << std::endl;
      return interrupt.exitStatus();
    } catch (const std::exception& e) {
      apps::closeProgressLine();
      removePartialSequence(out, created);
      throw std::runtime_error(std::string(e.what()) + " (the partial sequence in " + out + " was removed)");
    }
  } catch (const std::exception& ex) {
    std::cerr << "cnnsvo-synth: error: " << apps::errorMessage(ex) << std::endl;
    return 2;
  }
  return 0;
}
