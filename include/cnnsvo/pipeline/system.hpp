#pragma once
// The system (DESIGN.md data flow): the caller's thread tracks every frame; keyframes go to the
// DepthWorker thread (the network, or any DepthPredictor), whose depth maps reach the Mapper
// thread through its queue; the Mapper thread also updates the seeds with every tracked frame
// and runs local BA. Tracking never waits for the network, except when the tracker itself needs
// a depth prior now (the first frame, and re-seeding after a loss) and for the first map's
// second keyframe, whose seeds the mapper makes before tracking goes on.
//
// Queues and their policies when full:
//   depth requests  capacity depth_queue_capacity (1), DropOldest: when the network falls
//                   behind, the waiting keyframe is replaced by the newer one, so the network
//                   always works on the newest keyframe (a longer queue would only serve stale
//                   ones); the skipped keyframe gets seeds with the SVO prior (counted in
//                   depth_requests_dropped);
//   mapper events   capacity mapper_queue_capacity (4), Block: no frame or depth map is lost;
//                   a tracker that outruns the mapper waits for it.
// A depth map that arrives after later frames is applied to its keyframe's seeds, which are then
// updated with the frames tracked since (kept in a bounded buffer of replay_frames).
// A prediction that fails (throws) for a keyframe is counted and that keyframe takes the SVO
// prior, in both modes (the first map's second keyframe too); one the tracker itself needs
// (the first frame, re-seeding) fails addImage with the predictor's error. A depth map of the
// wrong type or size is such a failure (checked on the worker's thread). An error in the
// mapper's thread stops the mapping and is rethrown by the next addImage or finish().
//
// The map is shared: the tracker holds its lock while it processes a frame; the mapper takes it
// only for short reads and writes (Mapper::shareMap: the keyframes' features, promoted seeds,
// BA's problem and its write-back), not while it searches epipolar lines or Ceres solves; the
// network runs outside it. Nobody waits while holding it: the tracker sends its mapper events
// after the frame (an outbox), and releases the lock while it waits for a depth map; the mapper
// pops before it locks. So a full queue slows a producer down but cannot deadlock the three
// threads.
//
// Synchronous mode runs the same stages in order on the caller's thread: bit-for-bit repeatable.
// finish() (or the destructor) drains both queues and joins the threads.
#include <atomic>
#include <deque>
#include <map>
#include <future>
#include <memory>
#include <mutex>
#include <string>
#include <thread>
#include <variant>
#include <vector>

#include "cnnsvo/depth/depth_predictor.hpp"
#include "cnnsvo/mapping/mapper.hpp"
#include "cnnsvo/pipeline/bounded_queue.hpp"
#include "cnnsvo/tracking/frame_handler.hpp"

namespace cnnsvo::pipeline {

struct SystemOptions {
  config::VoParameters parameters;
  mapping::PriorKind prior = mapping::PriorKind::Cnn;
  bool synchronous = false;
  std::size_t depth_queue_capacity = 1;
  // Events the tracker may run ahead of the mapper: the map it tracks against lags by at most
  // as many frames. Unpaced, a tracker that never waited lost the mapper by tens of frames
  // (docs/BENCHMARKS.md, seventeenth session); at the camera's pace the queue stays short.
  std::size_t mapper_queue_capacity = 4;
  std::size_t replay_frames = 30;
  tracking::Initialisation initialisation = tracking::Initialisation::DepthPrior;
};

struct SystemStats {
  int frames = 0, keyframes = 0;
  int keyframes_seeded = 0;         // keyframes the mapper seeded (from a depth map or the SVO prior)
  int depth_maps = 0;               // of them, the ones seeded from a depth map
  int depth_requests_dropped = 0;   // keyframes skipped: the network behind, or a stop request
  int late_depth_maps = 0;          // applied after frames tracked since their keyframe
  int replayed_frames = 0;          // frames re-fed to late seeds
  int replay_frames_missed = 0;     // frames after a late keyframe older than the replay_frames kept
  int blocking_depth_requests = 0;  // first frame and re-seeding
  int depth_failures = 0;           // predictions that threw (the keyframe took the SVO prior)
  std::string first_depth_failure;  // its message
  std::vector<double> inference_ms; // per prediction, in the order they finished
  std::vector<double> map_wait_ms;  // per frame: how long the tracker waited for the map's lock
  mapping::MapperStats mapper;
};

class System {
 public:
  System(std::shared_ptr<const geometry::PinholeCamera> camera, SystemOptions options,
         std::unique_ptr<depth::DepthPredictor> predictor);
  ~System();
  System(const System&) = delete;
  System& operator=(const System&) = delete;

  // Tracks one grey image. `context` is what the predictor may need for this frame (the
  // simulated network's ground truth, a file's depth); it travels with keyframe requests.
  // The image and the context's images are copied: the depth worker and the mapper read them
  // later, while the caller may already be filling its buffers with the next frame.
  tracking::FrameReport addImage(const cv::Mat& image, double timestamp,
                                 const depth::FrameContext& context);
  // Drains the depth worker and the mapper, joins the threads. Idempotent. Rethrows the
  // mapper thread's error, if it had one (as addImage does).
  void finish();
  // A stop request (Ctrl-C): the keyframes whose depth requests still wait are seeded with the
  // SVO prior now instead of after their predictions (each seconds on a CPU device); the one in
  // hand finishes. Counted in depth_requests_dropped. Call before finish(); the tracker's thread.
  void skipQueuedDepth();

  // After finish(): the map and the figures (the map is not locked: no thread runs any more).
  const map::Map& map() const { return handler_.map(); }
  SystemStats stats() const;
  const SystemOptions& options() const { return options_; }

 private:
  struct DepthRequest {
    std::shared_ptr<map::Frame> frame;
    cv::Mat image;
    depth::FrameContext context;
    std::shared_ptr<std::promise<cv::Mat>> reply;  // set: the tracker waits for it
  };
  struct FrameEvent { std::shared_ptr<map::Frame> frame; };
  struct KeyframeEvent { std::shared_ptr<map::Frame> keyframe; };
  struct DepthEvent {
    std::shared_ptr<map::Frame> keyframe;
    cv::Mat depth;
    std::shared_ptr<std::promise<void>> applied;  // set: the tracker waits until it is applied
  };
  using MapperEvent = std::variant<FrameEvent, KeyframeEvent, DepthEvent>;

  cv::Mat depthNow(const map::Frame& frame);  // the tracker's blocking request
  // The predictor, timed (any thread that runs it: one at a time by construction).
  cv::Mat predict(const cv::Mat& image, const depth::FrameContext& context);
  void onKeyframe(const std::shared_ptr<map::Frame>& keyframe);
  void onFrame(const std::shared_ptr<map::Frame>& frame);
  void depthLoop();
  void mapperLoop();
  void countSeeded(const cv::Mat& depth);  // a keyframe seeded, from this depth map if not empty
  std::exception_ptr mapperError() const;
  void rethrowMapperError() const;  // the mapper thread's error, if it had one
  void apply(const MapperEvent& event);
  void seedKeyframe(const DepthEvent& event);
  void stop(bool drain);

  std::shared_ptr<const geometry::PinholeCamera> camera_;
  SystemOptions options_;
  std::unique_ptr<depth::DepthPredictor> predictor_;
  tracking::FrameHandler handler_;
  mapping::Mapper mapper_;
  mutable std::mutex map_mutex_;
  BoundedQueue<DepthRequest> depth_queue_;
  BoundedQueue<MapperEvent> mapper_queue_;
  std::thread depth_thread_, mapper_thread_;
  bool finished_ = false;

  void send(MapperEvent event) { outbox_.push_back(std::move(event)); }
  void flushOutbox();

  // Tracker side (caller's thread only).
  std::unique_lock<std::mutex>* tracker_lock_ = nullptr;  // held while a frame is processed
  std::vector<MapperEvent> outbox_;
  // Keyframes' depth requests, queued for the worker after the outbox: a fast predictor's depth
  // event must not reach the mapper before the keyframe's own.
  std::vector<DepthRequest> keyframe_requests_;
  // The images (and predictor contexts) of the newest frames by frame id: a depth request may
  // be for the frame being tracked, the one before (re-seeding), or a first keyframe some
  // frames back (the KLT initialisation makes its first frame a keyframe only at the second).
  struct Input {
    int frame_id = 0;
    cv::Mat image;
    depth::FrameContext context;
  };
  std::deque<Input> recent_inputs_;
  const Input& inputOf(int frame_id) const;
  std::pair<int, cv::Mat> last_blocking_depth_{-1, cv::Mat()};  // reused for its keyframe
  std::future<void> first_map_;  // the first two keyframes' seeds: waited for after the frame
  // Mapper side (mapper thread only).
  std::deque<std::shared_ptr<map::Frame>> recent_frames_;
  // Frames (keyframes included) the mapper has applied, and the count when each keyframe still
  // to be seeded joined: the frames after it, of which recent_frames_ keeps replay_frames.
  long frames_applied_ = 0;
  std::map<int, long> frames_applied_at_;
  // Counters written by several threads.
  std::atomic<int> frames_{0}, keyframes_{0}, keyframes_seeded_{0}, depth_maps_{0}, late_{0}, blocking_{0},
      replay_missed_{0};
  mutable std::mutex timing_mutex_;  // guards the four below
  std::vector<double> inference_ms_, map_wait_ms_;
  int depth_failures_ = 0;
  std::string first_depth_failure_;
  // The mapper thread's first error: it then stops mapping, and addImage and finish rethrow it.
  mutable std::mutex error_mutex_;
  std::exception_ptr mapper_error_;
};

}  // namespace cnnsvo::pipeline
