#pragma once
// A fresh folder under the system temp directory for one test, removed with everything in it.
// The name carries the test's name, the process id and a counter, so parallel test processes
// never share one.
#include <gtest/gtest.h>
#include <unistd.h>

#include <atomic>
#include <filesystem>
#include <fstream>
#include <string>

namespace cnnsvo::test {

// A path under the system temp directory no other process (another test binary, another clone's
// test run) and no other call of this process gets: the stem, the process id and a counter.
inline std::filesystem::path uniqueTempPath(const std::string& stem, const std::string& extension = "") {
  static std::atomic<int> counter{0};
  return std::filesystem::temp_directory_path() /
         ("cnnsvo_" + stem + "_" + std::to_string(::getpid()) + "_" + std::to_string(counter++) + extension);
}

class TempDir {
 public:
  TempDir() {
    const auto* info = ::testing::UnitTest::GetInstance()->current_test_info();
    path_ = uniqueTempPath(info ? info->name() : "test");
    std::filesystem::remove_all(path_);
    std::filesystem::create_directories(path_);
  }
  ~TempDir() {
    std::error_code ec;
    std::filesystem::remove_all(path_, ec);
  }
  TempDir(const TempDir&) = delete;
  TempDir& operator=(const TempDir&) = delete;

  const std::filesystem::path& path() const { return path_; }
  std::string str() const { return path_.string(); }
  std::string file(const std::string& name) const { return (path_ / name).string(); }
  std::string operator/(const std::string& rel) const { return file(rel); }
  // Writes `content` to a file in the folder; returns its path.
  std::string write(const std::string& name, const std::string& content) const {
    const std::string p = file(name);
    std::ofstream(p) << content;
    return p;
  }

 private:
  std::filesystem::path path_;
};

}  // namespace cnnsvo::test
