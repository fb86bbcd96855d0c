#include "cnnsvo/synth/builtin_drive.hpp"

#include <signal.h>
#include <unistd.h>

#include <atomic>
#include <cerrno>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>

#include "cnnsvo/error.hpp"
#include "cnnsvo/synth/sequence_writer.hpp"

namespace cnnsvo::synth {

namespace fs = std::filesystem;

namespace {
// Written last: a folder without it is incomplete and never used.
constexpr const char* kCompleteMarker = "complete";

std::string pathName(PathKind kind) {
  switch (kind) {
    case PathKind::Straight: return "straight";
    case PathKind::Curves: return "curves";
    case PathKind::StopAndGo: return "stop-and-go";
  }
  return "?";
}

bool isComplete(const fs::path& dir) {
  std::error_code ec;
  return fs::is_regular_file(dir / kCompleteMarker, ec);
}

void render(const BuiltinDriveSpec& spec, const fs::path& dir,
            const std::function<void(size_t, size_t)>& progress) {
  DriveOptions o;
  o.camera = kittiLikeCamera(spec.width, spec.height);
  o.seed = spec.seed;
  if (spec.trajectory.empty()) {
    PathOptions p;
    p.kind = spec.path;
    p.frames = spec.frames;
    p.rate_hz = o.rate_hz;
    o.poses = makeParametricPath(p);
    o.path_description = pathName(spec.path) + " (built-in drive v" +
                         std::to_string(kBuiltinDriveVersion) + ")";
  } else {
    o.poses = trajectorySlice(spec.trajectory, spec.first, spec.frames);
    o.path_description = spec.trajectory + " frames " + std::to_string(spec.first) + "-" +
                         std::to_string(spec.first + spec.frames - 1);
  }
  o.formation.faults = parseFaultSpec(spec.faults);
  writeKittiSequence(dir.string(), SyntheticDrive(o), progress);
  std::ofstream(dir / kCompleteMarker) << builtinDriveName(spec) << '\n';
}
}  // namespace

std::string defaultCacheRoot() {
  if (const char* dir = std::getenv("CNNSVO_CACHE_DIR"); dir && *dir) return dir;
  if (const char* xdg = std::getenv("XDG_CACHE_HOME"); xdg && *xdg)
    return (fs::path(xdg) / "cnnsvo").string();
  if (const char* home = std::getenv("HOME"); home && *home)
    return (fs::path(home) / ".cache" / "cnnsvo").string();
  return (fs::temp_directory_path() / "cnnsvo-cache").string();
}

std::string builtinDriveName(const BuiltinDriveSpec& s) {
  const std::string path =
      s.trajectory.empty() ? pathName(s.path)
                           : fs::path(s.trajectory).stem().string() + "-from" + std::to_string(s.first);
  std::string name = "builtin-drive-v" + std::to_string(kBuiltinDriveVersion) + "-" + path + "-" +
                     std::to_string(s.width) + "x" + std::to_string(s.height) + "-" +
                     std::to_string(s.frames) + "f-seed" + std::to_string(s.seed);
  // Distinct trajectory files of the same name and distinct fault lists get distinct folders.
  const std::string hashed = s.trajectory.empty() && s.faults.empty() ? "" : s.trajectory + "|" + s.faults;
  if (!hashed.empty()) {
    std::uint64_t h = 1469598103934665603ull;  // FNV-1a
    for (const char c : hashed) h = (h ^ std::uint8_t(c)) * 1099511628211ull;
    char hex[17];
    std::snprintf(hex, sizeof hex, "%016llx", static_cast<unsigned long long>(h));
    name += std::string("-") + hex;
  }
  return name;
}

namespace {
// Temporary folders of renders whose process is gone (killed by a signal mid-render: hundreds
// of MB each, under names no later run would reuse). ".tmp-NAME-PID-N"; a live process's stay.
void removeAbandonedRenders(const fs::path& root) {
  std::error_code ec;
  for (const auto& entry : fs::directory_iterator(root, ec)) {
    const std::string name = entry.path().filename().string();
    if (name.rfind(".tmp-", 0) != 0) continue;
    const auto last = name.rfind('-');
    const auto before = last == std::string::npos || last == 0 ? std::string::npos : name.rfind('-', last - 1);
    if (before == std::string::npos) continue;
    const std::string pid_text = name.substr(before + 1, last - before - 1);
    if (pid_text.empty() || pid_text.find_first_not_of("0123456789") != std::string::npos) continue;
    const long pid = std::stol(pid_text);
    if (pid <= 0 || pid == long(::getpid())) continue;
    if (::kill(pid_t(pid), 0) == -1 && errno == ESRCH) fs::remove_all(entry.path(), ec);
  }
}
}  // namespace

std::string ensureBuiltinDrive(const BuiltinDriveSpec& spec, const std::string& cache_root,
                               const std::function<void(size_t, size_t)>& progress) {
  const fs::path root(cache_root);
  const fs::path final_dir = root / builtinDriveName(spec);
  removeAbandonedRenders(root);  // on every use: a killed render's folder holds hundreds of MB
  if (isComplete(final_dir)) return final_dir.string();

  std::error_code ec;
  fs::create_directories(root, ec);
  if (!fs::is_directory(root)) throw InputError(cache_root, "cache folder", "a writable folder");
  // A private temporary folder per process and call: nobody else writes into it.
  static std::atomic<int> counter{0};
  const fs::path tmp = root / (".tmp-" + builtinDriveName(spec) + "-" +
                               std::to_string(::getpid()) + "-" + std::to_string(counter++));
  fs::remove_all(tmp, ec);
  try {
    render(spec, tmp, progress);
  } catch (...) {
    fs::remove_all(tmp, ec);
    throw;
  }
  // rename() of a folder onto a missing name is atomic; if another process finished first the
  // target exists and the rename fails: use theirs, drop ours.
  fs::rename(tmp, final_dir, ec);
  if (ec) {
    fs::remove_all(tmp, ec);
    if (!isComplete(final_dir))
      throw InputError(final_dir.string(), "cache folder", "a folder the built-in drive can be "
                                                           "moved into (rename failed)");
  }
  return final_dir.string();
}

}  // namespace cnnsvo::synth
