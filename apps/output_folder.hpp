#pragma once
// The output folder is made (or checked) before a program starts its work, so that a path that
// cannot hold results fails at once with a one-line error, not after a whole run.
#include <filesystem>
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

}  // namespace cnnsvo::apps
