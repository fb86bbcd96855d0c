#pragma once
// Ctrl-C (SIGINT) or SIGTERM during a long run. The first asks the run to stop after the frame in
// hand, so that the frames done so far reach the output files (a KITTI sequence takes minutes;
// losing all of it to one key press is what a user would not expect). The handler puts back the
// default action, so a second signal ends the program at once.
#include <atomic>
#include <csignal>
#include <string>

namespace cnnsvo::apps {

class InterruptRequest {
 public:
  InterruptRequest() {
    caught() = 0;
    struct sigaction action {};
    action.sa_handler = [](int signal) { caught() = signal; };
    sigemptyset(&action.sa_mask);
    // SA_RESETHAND: the second signal takes the default action. SA_RESTART: a read that the
    // signal interrupts on another thread (an image, a depth map) resumes instead of failing.
    action.sa_flags = SA_RESETHAND | SA_RESTART;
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
  struct sigaction previous_int_ {}, previous_term_ {};
};

}  // namespace cnnsvo::apps
