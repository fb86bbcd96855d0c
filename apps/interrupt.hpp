#pragma once
// Ctrl-C (SIGINT) or SIGTERM during a long run. The first asks the run to stop after the frame in
// hand, so that the frames done so far reach the output files (a KITTI sequence takes minutes;
// losing all of it to one key press is what a user would not expect). A second signal a second
// or more after the first ends the program at once; one sooner is the same request delivered
// twice (GNU timeout signals the program and then its whole process group).
#include <atomic>
#include <csignal>
#include <cstdint>
#include <ctime>
#include <string>

namespace cnnsvo::apps {

class InterruptRequest {
 public:
  InterruptRequest() {
    caught() = 0;
    struct sigaction action {};
    action.sa_handler = &onSignal;
    sigemptyset(&action.sa_mask);
    // SA_RESTART: a read that the signal interrupts on another thread (an image, a depth map)
    // resumes instead of failing.
    action.sa_flags = SA_RESTART;
    sigaction(SIGINT, &action, &previous_int_);
    sigaction(SIGTERM, &action, &previous_term_);
  }
  ~InterruptRequest() {
    sigaction(SIGINT, &previous_int_, nullptr);
    sigaction(SIGTERM, &previous_term_, nullptr);
  }
  InterruptRequest(const InterruptRequest&) = delete;
  InterruptRequest& operator=(const InterruptRequest&) = delete;

  bool requested() const { return caught() != 0; }
  std::string signalName() const { return caught() == SIGTERM ? "SIGTERM" : "SIGINT"; }
  // The shell's convention for a program ended by a signal: 128 + its number.
  int exitStatus() const { return 128 + caught(); }

 private:
  // Lock-free, so the handler may store to it, and atomic, since the handler may run on the
  // depth worker's or the mapper's thread while the tracker's thread reads it.
  static std::atomic<int>& caught() {
    static_assert(std::atomic<int>::is_always_lock_free);
    static std::atomic<int> signal{0};
    return signal;
  }
  static std::atomic<std::int64_t>& caughtAtNs() {
    static_assert(std::atomic<std::int64_t>::is_always_lock_free);
    static std::atomic<std::int64_t> ns{0};
    return ns;
  }
  // Only async-signal-safe calls: clock_gettime, sigaction, raise.
  static void onSignal(int signal) {
    timespec now{};
    clock_gettime(CLOCK_MONOTONIC, &now);
    const std::int64_t ns = std::int64_t(now.tv_sec) * 1'000'000'000 + now.tv_nsec;
    if (caught() == 0) {
      caughtAtNs() = ns;
      caught() = signal;
      return;
    }
    if (ns - caughtAtNs() < 1'000'000'000) return;  // the first request, delivered again
    struct sigaction default_action {};
    default_action.sa_handler = SIG_DFL;
    sigemptyset(&default_action.sa_mask);
    sigaction(signal, &default_action, nullptr);
    raise(signal);
  }
  struct sigaction previous_int_ {}, previous_term_ {};
};

}  // namespace cnnsvo::apps
