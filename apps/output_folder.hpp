#pragma once
// The output folder is made (or checked) before a program starts its work, so that a path that
// cannot hold results fails at once with a one-line error, not after a whole run.
#include <stdlib.h>
#include <unistd.h>

#include <algorithm>
#include <filesystem>
#include <fstream>
#include <string>
#include <stdexcept>
#include <system_error>
#include <vector>

#include "cnnsvo/error.hpp"

namespace cnnsvo::apps {

// An existing folder that takes new files, asked by making one (a permission test would pass
// root on a read-only mount, and miss ACLs): `shown` is the path the user gave.
inline void requireWritableFolder(const std::filesystem::path& folder, const std::string& option,
                                  const std::string& shown) {
  // A new name of its own (mkstemp: O_EXCL), so an existing file cannot pass for the probe and a
  // run beside this one (another container's same pid) cannot race it.
  std::string probe = (folder / ".cnnsvo-write-test-XXXXXX").string();
  const int fd = ::mkstemp(probe.data());
  if (fd < 0) throw InputError(option, shown, "a folder that takes new files (" + folder.string() + " does not)");
  ::close(fd);
  ::unlink(probe.c_str());
}

inline void prepareOutputFolder(const std::filesystem::path& folder, const std::string& option) {
  namespace fs = std::filesystem;
  std::error_code ec;
  if (fs::exists(folder, ec) && !fs::is_directory(folder, ec))
    throw InputError(option, folder.string(), "a folder (it is an existing file)");
  fs::create_directories(folder, ec);
  if (ec || !fs::is_directory(folder))
    throw InputError(option, folder.string(), "a folder that can be created (" + ec.message() + ")");
  requireWritableFolder(folder, option, folder.string());
}

// A file `option` will write, checked before the work that makes it: not a folder, in an
// existing folder that takes new files.
inline void requireWritableFile(const std::filesystem::path& file, const std::string& option) {
  namespace fs = std::filesystem;
  std::error_code ec;
  if (file.filename().empty() || fs::is_directory(file, ec))
    throw InputError(option, file.string(), "a file path (it is a folder)");
  const fs::path folder = file.parent_path().empty() ? fs::path(".") : file.parent_path();
  if (!fs::is_directory(folder, ec))
    throw InputError(option, file.string(), "a path in an existing folder (" + folder.string() + " is not one)");
  requireWritableFolder(folder, option, file.string());
}

// An input of the run, named by the option (or argument) that gave it.
struct NamedInput {
  std::string option;
  std::filesystem::path path;
};

// An output that is one of the run's inputs (the same file, by any path or link) would replace
// it: refused before anything is written. A path that does not exist yet is no input.
inline void requireNotAnInput(const std::filesystem::path& output, const std::string& option,
                              const std::vector<NamedInput>& inputs) {
  namespace fs = std::filesystem;
  std::error_code ec;
  if (!fs::exists(output, ec)) return;
  for (const auto& in : inputs) {
    if (in.path.empty() || !fs::equivalent(output, in.path, ec)) continue;
    throw InputError(option, output.string(), "a file other than " + in.option + "'s (the run would overwrite its input)");
  }
}

// The same for each of the files `names` a run writes into `folder`.
inline void requireNoOutputIsAnInput(const std::filesystem::path& folder, const std::vector<std::string>& names,
                                     const std::string& option, const std::vector<NamedInput>& inputs) {
  for (const auto& name : names) requireNotAnInput(folder / name, option + " " + name, inputs);
}

// An output file inside an input folder (a dataset's, by any path or link) could replace one
// of its files: refused before anything is written.
inline void requireOutsideFolder(const std::filesystem::path& output, const std::string& option,
                                 const std::filesystem::path& folder, const std::string& folder_option) {
  namespace fs = std::filesystem;
  std::error_code ec;
  fs::path in = fs::weakly_canonical(fs::absolute(folder), ec);
  if (ec) return;
  const fs::path out = fs::weakly_canonical(fs::absolute(output), ec);
  if (ec) return;
  if (in.filename().empty()) in = in.parent_path();  // "dataset/": its trailing empty element
  if (std::mismatch(in.begin(), in.end(), out.begin(), out.end()).first == in.end())
    throw InputError(option, output.string(),
                     "a file outside " + folder_option + " " + folder.string() + " (its files are the run's inputs)");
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

// The files one run writes into a folder, as a set: each is written under a temporary name
// beside its final one (".incoming-" + name, same folder, so the move is a rename), and only
// when every one is complete does commit() move them into place and remove the set's other
// names (an earlier run's errors.png, say, that this run has no reason to write). A write that
// fails, or a run that is killed while writing, leaves the earlier run's files as they were;
// its own temporary files are removed (killed outright, it leaves them, hidden, for the next
// run into the folder to remove).
class OutputSet {
 public:
  // `names`: every file a run of the program may write into `folder`.
  OutputSet(std::filesystem::path folder, std::vector<std::string> names)
      : folder_(std::move(folder)), names_(std::move(names)) {
    for (const auto& name : names_) std::filesystem::remove(incoming(name), ignored_);
  }
  OutputSet(const OutputSet&) = delete;
  OutputSet& operator=(const OutputSet&) = delete;
  ~OutputSet() {
    if (committed_) return;
    for (const auto& name : written_) std::filesystem::remove(incoming(name), ignored_);
  }

  // Writes `name` by `write_to(path)` into its temporary file; it joins the set moved into place
  // by commit(). An InputError of the writer names `name` in the folder, not the temporary file.
  template <class Writer>
  void write(const std::string& name, Writer&& write_to) {
    if (std::find(names_.begin(), names_.end(), name) == names_.end())
      throw std::logic_error("OutputSet: " + name + " is not one of the program's outputs");
    if (std::find(written_.begin(), written_.end(), name) == written_.end()) written_.push_back(name);
    try {
      write_to(incoming(name));
    } catch (const InputError& e) {
      throw InputError((folder_ / name).string(), e.field(), e.expected());
    }
  }

  // Renames file by file: a folder in a file's place is found before any moves; a rename that
  // fails after others (a disk error, the process killed in these microseconds) leaves those
  // already moved beside the earlier run's others, and says which it could not replace.
  void commit() {
    namespace fs = std::filesystem;
    for (const auto& name : written_)
      if (std::error_code ec; fs::is_directory(folder_ / name, ec))
        throw InputError((folder_ / name).string(), "file", "a file the run can replace (it is a folder)");
    for (const auto& name : written_) {
      std::error_code ec;
      fs::rename(incoming(name), folder_ / name, ec);
      if (ec)
        throw InputError((folder_ / name).string(), "file",
                         "a file that can be replaced (" + ec.message() + "; the files before it in the set were)");
    }
    for (const auto& name : names_)
      if (std::find(written_.begin(), written_.end(), name) == written_.end()) fs::remove(folder_ / name, ignored_);
    committed_ = true;
  }

 private:
  std::filesystem::path incoming(const std::string& name) const { return folder_ / (".incoming-" + name); }

  std::filesystem::path folder_;
  std::vector<std::string> names_, written_;
  bool committed_ = false;
  mutable std::error_code ignored_;  // a leftover that cannot be removed is overwritten later
};

}  // namespace cnnsvo::apps
