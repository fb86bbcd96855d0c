#include "cnnsvo/synth/builtin_drive.hpp"

#include <unistd.h>

#include <atomic>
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
  PathOptions p;
  p.kind = spec.path;
  p.frames = spec.frames;
  p.rate_hz = o.rate_hz;
  o.poses = makeParametricPath(p);
  o.path_description = pathName(spec.path) + " (built-in drive v" +
                       std::to_string(kBuiltinDriveVersion) + ")";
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
  return "builtin-drive-v" + std::to_string(kBuiltinDriveVersion) + "-" + pathName(s.path) + "-" +
         std::to_string(s.width) + "x" + std::to_string(s.height) + "-" +
         std::to_string(s.frames) + "f-seed" + std::to_string(s.seed);
}

std::string ensureBuiltinDrive(const BuiltinDriveSpec& spec, const std::string& cache_root,
                               const std::function<void(size_t, size_t)>& progress) {
  const fs::path root(cache_root);
  const fs::path final_dir = root / builtinDriveName(spec);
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
