#pragma once
// Progress on stderr with the rate in frames/s: on a terminal a one-line bar redrawn in place (at
// most a few times a second, so it costs nothing per frame); elsewhere a line per tenth done.
#include <unistd.h>

#include <algorithm>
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
      : label_(std::move(label)), unit_(std::move(unit)), total_(total),
        interactive_(isatty(fileno(stderr)) == 1) {}

  void update(size_t done) {
    if (interactive_) redraw(done);
    else logTenth(done);
  }

 private:
  double rate(size_t done) const {
    const double seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start_).count();
    return seconds > 0.1 ? double(done) / seconds : 0.0;
  }

  // A terminal: one line, redrawn in place.
  void redraw(size_t done) {
    const auto now = std::chrono::steady_clock::now();
    if (done < total_ && now - last_draw_ < std::chrono::milliseconds(200)) return;
    last_draw_ = now;
    const int width = 30;
    const int filled = total_ ? int(double(width) * double(done) / double(total_)) : width;
    std::fprintf(stderr, "\r%s [%s%s] %zu/%zu", label_.c_str(), std::string(size_t(filled), '#').c_str(),
                 std::string(size_t(width - filled), '.').c_str(), done, total_);
    if (const double r = rate(done); r > 0) std::fprintf(stderr, "  %.1f %s/s", r, unit_.c_str());
    progressLineOpen() = done < total_;
    if (!progressLineOpen()) std::fprintf(stderr, "\n");
    std::fflush(stderr);
  }

  // A log file or a pipe (CI, a script): a whole line at each tenth, not a redraw per frame
  // that the file would keep as one endless line.
  void logTenth(size_t done) {
    const size_t tenth = total_ ? std::min<size_t>(10, done * 10 / total_) : 10;
    if (tenth <= logged_tenths_) return;
    logged_tenths_ = tenth;
    std::fprintf(stderr, "%s: %zu/%zu (%zu %%)", label_.c_str(), done, total_, total_ ? done * 100 / total_ : 100);
    if (const double r = rate(done); r > 0) std::fprintf(stderr, ", %.1f %s/s", r, unit_.c_str());
    std::fprintf(stderr, "\n");
    std::fflush(stderr);
  }

  std::string label_, unit_;
  size_t total_;
  bool interactive_;
  size_t logged_tenths_ = 0;
  std::chrono::steady_clock::time_point start_ = std::chrono::steady_clock::now();
  std::chrono::steady_clock::time_point last_draw_{};
};

}  // namespace cnnsvo::apps
