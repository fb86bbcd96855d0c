#pragma once
// A one-line terminal progress bar with the rate in frames/s, redrawn in place on stderr
// (at most a few times a second, so it costs nothing per frame).
#include <chrono>
#include <cstdio>
#include <string>

namespace cnnsvo::apps {

// Whether a bar's line is drawn and not yet ended, so that an error message can start on a line
// of its own without leaving an empty one.
inline bool& progressLineOpen() {
  static bool open = false;
  return open;
}
inline void closeProgressLine() {
  if (!progressLineOpen()) return;
  std::fputc('\n', stderr);
  progressLineOpen() = false;
}

class ProgressBar {
 public:
  // `unit` names what is counted, for the rate ("frames" -> "frames/s").
  ProgressBar(std::string label, size_t total, std::string unit = "frames")
      : label_(std::move(label)), unit_(std::move(unit)), total_(total) {}

  void update(size_t done) {
    const auto now = std::chrono::steady_clock::now();
    if (done < total_ && now - last_draw_ < std::chrono::milliseconds(200)) return;
    last_draw_ = now;
    const double seconds = std::chrono::duration<double>(now - start_).count();
    const int width = 30;
    const int filled = total_ ? int(double(width) * double(done) / double(total_)) : width;
    std::fprintf(stderr, "\r%s [%s%s] %zu/%zu", label_.c_str(), std::string(size_t(filled), '#').c_str(),
                 std::string(size_t(width - filled), '.').c_str(), done, total_);
    if (seconds > 0.1) std::fprintf(stderr, "  %.1f %s/s", double(done) / seconds, unit_.c_str());
    progressLineOpen() = done < total_;
    if (!progressLineOpen()) std::fprintf(stderr, "\n");
    std::fflush(stderr);
  }

 private:
  std::string label_, unit_;
  size_t total_;
  std::chrono::steady_clock::time_point start_ = std::chrono::steady_clock::now();
  std::chrono::steady_clock::time_point last_draw_{};
};

}  // namespace cnnsvo::apps
