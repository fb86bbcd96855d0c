#pragma once
// The output folder is made (or checked) before a program starts its work, so that a path that
// cannot hold results fails at once with a one-line error, not after a whole run.
#include <filesystem>
#include <fstream>
#include <string>
#include <system_error>

#include "cnnsvo/error.hpp"

namespace cnnsvo::apps {

inline void prepareOutputFolder(const std::filesystem::path& folder, const std::string& option) {
  namespace fs = std::filesystem;
  std::error_code ec;
  if (fs::exists(folder, ec) && !fs::is_directory(folder, ec))
    throw InputError(option, folder.string(), "a folder (it is an existing file)");
  fs::create_directories(folder, ec);
  if (ec || !fs::is_directory(folder))
    throw InputError(option, folder.string(), "a folder that can be created (" + ec.message() + ")");
}

// The whole of `text` in `path`, or an InputError naming it: not writable, or the disk full (a
// truncated file must not pass for a complete one, so the stream is checked after its flush).
inline void writeTextFile(const std::filesystem::path& path, const std::string& text) {
  std::ofstream out(path);
  if (!out) throw InputError(path.string(), "file", "a writable file");
  out << text;
  out.close();
  if (!out) throw InputError(path.string(), "file", "a complete write (is the disk full?)");
}

}  // namespace cnnsvo::apps
