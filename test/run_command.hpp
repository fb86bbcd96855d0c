#pragma once
// Running the programs in build/bin from the tests, as a user's shell would: exit status,
// stdout and stderr captured separately.
#include <sys/wait.h>

#include <array>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <string>

namespace cnnsvo::test {

struct CommandResult {
  int exit_code = -1;
  std::string out, err;
};

// Runs `cmd` through the shell; stderr goes through a file in `scratch_dir`.
inline CommandResult runCommand(const std::string& cmd, const std::filesystem::path& scratch_dir) {
  const std::filesystem::path err_file = scratch_dir / "stderr.txt";
  CommandResult r;
  FILE* pipe = popen((cmd + " 2>" + err_file.string()).c_str(), "r");
  if (!pipe) return r;
  std::array<char, 4096> buf{};
  size_t n;
  while ((n = fread(buf.data(), 1, buf.size(), pipe)) > 0) r.out.append(buf.data(), n);
  const int status = pclose(pipe);
  r.exit_code = WIFEXITED(status) ? WEXITSTATUS(status) : -1;
  std::ifstream e(err_file);
  r.err.assign(std::istreambuf_iterator<char>(e), {});
  return r;
}

inline int countLines(const std::string& s) {
  int n = 0;
  for (char c : s) n += c == '\n';
  return n;
}

}  // namespace cnnsvo::test
