#include "cnnsvo/synth/builtin_drive.hpp"

#include <fcntl.h>
#include <sys/file.h>
#include <unistd.h>

#include <atomic>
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
// A render's temporary folder holds this file, locked (flock) while the render runs: the lock
// goes with the process however it ends, on any host or PID namespace sharing the cache.
constexpr const char* kRenderLock = ".rendering";
constexpr const char* kRenderPrefix = ".tmp-builtin-drive-v";

// The lock of a render in progress (an exclusive flock on dir/.rendering), released when the
// object goes: -1 when it could not be taken.
class RenderLock {
 public:
  RenderLock(const fs::path& dir, bool wait) {
    fd_ = ::open((dir / kRenderLock).c_str(), wait ? O_CREAT | O_RDWR | O_CLOEXEC : O_RDWR | O_CLOEXEC, 0644);
    if (fd_ >= 0 && ::flock(fd_, wait ? LOCK_EX : LOCK_EX | LOCK_NB) != 0) {
      ::close(fd_);
      fd_ = -1;
    }
  }
  ~RenderLock() {
    if (fd_ >= 0) ::close(fd_);
  }
  RenderLock(const RenderLock&) = delete;
  RenderLock& operator=(const RenderLock&) = delete;
  bool held() const { return fd_ >= 0; }

 private:
  int fd_ = -1;
};

// Temporary folders of renders whose process is gone (killed by a signal mid-render: hundreds
// of MB each, under names no later run reuses): those named as a render's whose lock can be
// taken. Best effort: whatever else the cache holds, and any error, is left alone.
void removeAbandonedRenders(const fs::path& root) {
  std::error_code ec;
  fs::directory_iterator it(root, ec), end;
  for (; !ec && it != end; it.increment(ec)) {
    const fs::path dir = it->path();
    if (dir.filename().string().rfind(kRenderPrefix, 0) != 0 || !fs::is_directory(dir, ec)) continue;
    std::error_code lock_ec;
    if (!fs::exists(dir / kRenderLock, lock_ec)) continue;  // not made by a render (or not yet locked)
    if (!RenderLock(dir, /*wait=*/false).held()) continue;  // a render in progress
    fs::remove_all(dir, lock_ec);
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
  fs::create_directories(tmp, ec);
  try {
    const RenderLock lock(tmp, /*wait=*/true);
    if (!lock.held()) throw InputError(tmp.string(), "cache folder", "a folder a render can lock");
    render(spec, tmp, progress);
    fs::remove(tmp / kRenderLock, ec);  // the drive's files only (the lock goes with the object)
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
