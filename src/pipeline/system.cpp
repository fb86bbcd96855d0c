#include "cnnsvo/pipeline/system.hpp"

#include "cnnsvo/error.hpp"

#include <algorithm>
#include <chrono>
#include <stdexcept>

namespace cnnsvo::pipeline {

System::System(std::shared_ptr<const geometry::PinholeCamera> camera, SystemOptions options,
               std::unique_ptr<depth::DepthPredictor> predictor)
    : camera_(std::move(camera)),
      options_(std::move(options)),
      predictor_(std::move(predictor)),
      handler_(camera_, tracking::FrameHandlerOptions{options_.parameters, options_.initialisation},
               [this](const map::Frame& f) { return depthNow(f); }),
      mapper_(handler_.map(), mapping::mapperOptions(options_.parameters, options_.prior)),
      depth_queue_(options_.depth_queue_capacity, FullPolicy::DropOldest),
      mapper_queue_(options_.mapper_queue_capacity, FullPolicy::Block) {
  // Seeds from the network's depth must meet a map at the network's scale; a KLT map has an
  // arbitrary one (median depth map_scale).
  if (options_.prior == mapping::PriorKind::Cnn &&
      options_.initialisation == tracking::Initialisation::KltHomography)
    throw InputError("system options", "initialisation klt with the cnn prior",
                     "the depth initialisation (the CNN prior needs the map at the network's scale), or the svo prior");
  handler_.on_keyframe = [this](const std::shared_ptr<map::Frame>& kf) { onKeyframe(kf); };
  handler_.on_frame = [this](const std::shared_ptr<map::Frame>& f) { onFrame(f); };
  if (!options_.synchronous) {
    mapper_.shareMap(&map_mutex_);  // it locks the map for its reads and writes only
    depth_thread_ = std::thread([this] { depthLoop(); });
    mapper_thread_ = std::thread([this] { mapperLoop(); });
  }
}

System::~System() { stop(/*drain=*/false); }

tracking::FrameReport System::addImage(const cv::Mat& image, double timestamp,
                                       const depth::FrameContext& context) {
  if (finished_) throw std::logic_error("System::addImage after finish()");
  rethrowMapperError();
  // See system.hpp: the threads outlive the caller's buffers, the context's images included.
  const cv::Mat own = image.clone();
  depth::FrameContext own_context = context;
  own_context.ground_truth_depth = context.ground_truth_depth.clone();
  own_context.file_depth = context.file_depth.clone();
  own_context.color = context.color.clone();
  recent_inputs_.push_back(Input{frames_, own, std::move(own_context)});  // frame ids count the images from 0
  while (recent_inputs_.size() > std::max<std::size_t>(options_.replay_frames, 2)) recent_inputs_.pop_front();
  ++frames_;
  tracking::FrameReport report;
  {
    const auto asked = std::chrono::steady_clock::now();
    std::unique_lock<std::mutex> lock(map_mutex_);
    {
      std::lock_guard<std::mutex> timing_lock(timing_mutex_);
      map_wait_ms_.push_back(std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - asked).count());
    }
    tracker_lock_ = &lock;
    try {
      report = handler_.addImage(own, timestamp);
    } catch (...) {
      // What the frame already sent still reaches the mapper and the worker (its keyframe is
      // in the map), after the lock: a full queue must not block while holding it.
      tracker_lock_ = nullptr;
      lock.unlock();
      flushOutbox();
      throw;
    }
    tracker_lock_ = nullptr;
  }
  flushOutbox();
  // The first map is complete before tracking goes on (outside the lock: the mapper needs it).
  if (first_map_.valid()) first_map_.get();
  return report;
}

void System::flushOutbox() {
  for (auto& event : outbox_) mapper_queue_.push(std::move(event));
  outbox_.clear();
  // Now that the mapper has the keyframes, the worker may answer for them.
  for (auto& request : keyframe_requests_) {
    std::optional<DepthRequest> dropped;
    depth_queue_.push(std::move(request), &dropped);
    // The network is behind: the skipped keyframe still gets seeds, with the SVO prior.
    if (dropped && dropped->frame) mapper_queue_.push(DepthEvent{dropped->frame, cv::Mat(), nullptr});
  }
  keyframe_requests_.clear();
}

// The tracker needs this frame's depth prior now: computed on this thread in synchronous mode,
// else asked of the depth worker and waited for (the worker runs requests in order).
cv::Mat System::depthNow(const map::Frame& frame) {
  ++blocking_;
  cv::Mat depth;
  const Input& input = inputOf(frame.id());
  const cv::Mat& image = input.image;
  const depth::FrameContext& context = input.context;
  if (options_.synchronous) {
    depth = predict(image, context);
  } else {
    auto reply = std::make_shared<std::promise<cv::Mat>>();
    auto answer = reply->get_future();
    std::optional<DepthRequest> dropped;
    depth_queue_.push(DepthRequest{nullptr, image, context, reply}, &dropped);
    // A waiting keyframe request made room for this one: that keyframe takes the SVO prior.
    if (dropped && dropped->frame) send(DepthEvent{dropped->frame, cv::Mat(), nullptr});
    // The map is released while the network works: the depth worker may have to wait for the
    // mapper, which needs the map. The mapper may apply queued events meanwhile (seed updates,
    // candidates promoted into keyframes): the tracker asks for depth before it reprojects the
    // map (a first frame, a re-seeding), or, for the second keyframe, after the keyframe joined
    // the map, where those events only add to it.
    if (tracker_lock_) tracker_lock_->unlock();
    std::exception_ptr error;
    try {
      depth = answer.get();
    } catch (const std::future_error&) {  // dropped behind newer requests, or shutting down
      depth = cv::Mat();
    } catch (...) {  // the prediction failed: the tracker's caller hears of it, map relocked
      error = std::current_exception();
    }
    if (tracker_lock_) tracker_lock_->lock();
    if (error) std::rethrow_exception(error);
  }
  last_blocking_depth_ = {frame.id(), depth};
  return depth;
}

const System::Input& System::inputOf(int frame_id) const {
  for (const Input& input : recent_inputs_)
    if (input.frame_id == frame_id) return input;
  throw std::runtime_error("System: the image of frame " + std::to_string(frame_id) +
                           " is no longer kept (replay_frames " + std::to_string(options_.replay_frames) + ")");
}

cv::Mat System::predict(const cv::Mat& image, const depth::FrameContext& context) {
  const auto start = std::chrono::steady_clock::now();
  try {
    cv::Mat depth = predictor_->predict(image, *camera_, context);
    // Checked here, on the worker's thread, so that a wrong map is a failed prediction (its
    // keyframe takes the SVO prior) and not an error in the mapper's thread.
    if (!depth.empty() && (depth.type() != CV_32FC1 || depth.cols != camera_->width() || depth.rows != camera_->height()))
      throw InputError(context.source, "depth map of frame " + std::to_string(context.frame_index),
                       "CV_32FC1 of " + std::to_string(camera_->width()) + "x" + std::to_string(camera_->height()) +
                           " from the depth predictor (got " + std::to_string(depth.cols) + "x" +
                           std::to_string(depth.rows) + ", type " + std::to_string(depth.type()) + ")");
    const double ms =
        std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - start).count();
    std::lock_guard<std::mutex> lock(timing_mutex_);
    inference_ms_.push_back(ms);
    return depth;
  } catch (const std::exception& e) {
    std::lock_guard<std::mutex> lock(timing_mutex_);
    if (depth_failures_++ == 0) first_depth_failure_ = e.what();
    throw;
  }
}

void System::onKeyframe(const std::shared_ptr<map::Frame>& keyframe) {
  ++keyframes_;
  // The first keyframe's depth (or a re-seeded one's) was just computed for the tracker.
  const bool have_depth = last_blocking_depth_.first == keyframe->id() && !last_blocking_depth_.second.empty();
  const bool cnn = options_.prior == mapping::PriorKind::Cnn;
  if (options_.synchronous) {
    mapper_.keyframeAdded(keyframe);
    cv::Mat depth;
    try {
      if (cnn) {
        const Input& input = inputOf(keyframe->id());
        depth = have_depth ? last_blocking_depth_.second : predict(input.image, input.context);
      }
    } catch (const std::exception&) {
      depth = cv::Mat();  // as in the threaded flow: counted, and the keyframe takes the SVO prior
    }
    mapper_.keyframeDepth(keyframe, depth);
    countSeeded(depth);
    return;
  }
  send(KeyframeEvent{keyframe});
  // The map's own count, not this run's: a restarted initialisation starts a first map again.
  if (handler_.map().size() <= 2) {
    // The first map: its depth now (the first keyframe's was computed for the tracker), and
    // the tracker waits after this frame until the mapper applied it. Waiting for the second
    // keyframe's depth too (DESIGN.md waits for the first only) is measured: asked for like a
    // later keyframe's, with the tracker waiting only for the two-view BA, 4 of the 13
    // benchmark scenes lost frame 7 or 8 in threaded unpaced runs, twice over (none with the
    // wait): the first keyframe's points thin out before the second's seeds become points
    // (docs/BENCHMARKS.md, thirtieth session). It costs one network latency per first map.
    cv::Mat depth;
    try {
      if (cnn) depth = have_depth ? last_blocking_depth_.second : depthNow(*keyframe);
    } catch (const std::exception&) {
      depth = cv::Mat();  // counted by predict(); the keyframe takes the SVO prior, as in synchronous mode
    }
    auto applied = std::make_shared<std::promise<void>>();
    first_map_ = applied->get_future();
    send(DepthEvent{keyframe, depth, applied});
  } else if (!cnn || have_depth) {
    send(DepthEvent{keyframe, cnn ? last_blocking_depth_.second : cv::Mat(), nullptr});
  } else {
    const Input& input = inputOf(keyframe->id());
    keyframe_requests_.push_back(DepthRequest{keyframe, input.image, input.context, nullptr});
  }
}

void System::countSeeded(const cv::Mat& depth) {
  ++keyframes_seeded_;
  if (!depth.empty()) ++depth_maps_;
}

void System::onFrame(const std::shared_ptr<map::Frame>& frame) {
  if (options_.synchronous)
    mapper_.addFrame(frame);
  else
    send(FrameEvent{frame});
}

void System::depthLoop() {
  while (auto request = depth_queue_.pop()) {
    cv::Mat depth;
    try {
      depth = predict(request->image, request->context);
    } catch (...) {
      // The tracker gets the error if it waits; a keyframe still gets its seeds, with the SVO
      // prior (an empty depth map), so no keyframe is lost to a failed prediction.
      if (request->reply) request->reply->set_exception(std::current_exception());
      if (request->frame) mapper_queue_.push(DepthEvent{request->frame, cv::Mat(), nullptr});
      continue;
    }
    if (request->reply) request->reply->set_value(depth);
    if (request->frame) mapper_queue_.push(DepthEvent{request->frame, depth, nullptr});
  }
}

void System::mapperLoop() {
  while (auto event = mapper_queue_.pop()) {
    std::exception_ptr error = mapperError();
    if (!error) {
      try {
        apply(*event);
        continue;
      } catch (...) {
        // An exception here would end the process (std::terminate); the tracker's caller hears
        // of it instead, at its next addImage or finish().
        error = std::current_exception();
        std::lock_guard<std::mutex> lock(error_mutex_);
        mapper_error_ = error;
      }
    }
    // The mapper has stopped: whoever waits for this event is released with its error.
    if (const auto* d = std::get_if<DepthEvent>(&*event); d && d->applied) d->applied->set_exception(error);
  }
}

std::exception_ptr System::mapperError() const {
  std::lock_guard<std::mutex> lock(error_mutex_);
  return mapper_error_;
}

void System::rethrowMapperError() const {
  if (const std::exception_ptr error = mapperError()) std::rethrow_exception(error);
}

void System::apply(const MapperEvent& event) {
  if (const auto* f = std::get_if<FrameEvent>(&event)) {
    mapper_.addFrame(f->frame);
    ++frames_applied_;
    recent_frames_.push_back(f->frame);
    while (recent_frames_.size() > options_.replay_frames) recent_frames_.pop_front();
  } else if (const auto* k = std::get_if<KeyframeEvent>(&event)) {
    mapper_.keyframeAdded(k->keyframe);
    frames_applied_at_[k->keyframe->id()] = ++frames_applied_;
    recent_frames_.push_back(k->keyframe);
    while (recent_frames_.size() > options_.replay_frames) recent_frames_.pop_front();
  } else if (const auto* d = std::get_if<DepthEvent>(&event)) {
    seedKeyframe(*d);
  }
}

void System::seedKeyframe(const DepthEvent& d) {
  // Frames tracked after the keyframe, oldest first: they measure its new seeds now.
  std::vector<std::shared_ptr<map::Frame>> since;
  for (const auto& f : recent_frames_)
    if (f->id() > d.keyframe->id()) since.push_back(f);
  if (!since.empty() && !d.depth.empty()) ++late_;  // a depth map, not a keyframe seeded without
  if (const auto at = frames_applied_at_.find(d.keyframe->id()); at != frames_applied_at_.end()) {
    replay_missed_ += int(frames_applied_ - at->second - long(since.size()));
    frames_applied_at_.erase(at);
  }
  mapper_.keyframeDepth(d.keyframe, d.depth, since);
  countSeeded(d.depth);
  if (d.applied) d.applied->set_value();
}

void System::skipQueuedDepth() {
  if (options_.synchronous || finished_) return;
  flushOutbox();  // the keyframes' own events first, as ever
  for (auto& request : depth_queue_.takeAll())
    if (request.frame) mapper_queue_.push(DepthEvent{request.frame, cv::Mat(), nullptr});
}

void System::finish() {
  stop(/*drain=*/true);
  rethrowMapperError();
}

void System::stop(bool drain) {
  if (finished_) return;
  finished_ = true;
  if (options_.synchronous) return;
  // The depth worker first: its last results still go to the mapper, which drains after it.
  // Without draining (destruction mid-run), both queues are closed at once: what is queued is
  // still delivered, which is bounded by their capacities.
  depth_queue_.close();
  if (!drain) mapper_queue_.close();
  if (depth_thread_.joinable()) depth_thread_.join();
  mapper_queue_.close();
  if (mapper_thread_.joinable()) mapper_thread_.join();
}

SystemStats System::stats() const {
  std::lock_guard<std::mutex> lock(map_mutex_);
  SystemStats s;
  s.frames = frames_;
  s.keyframes = keyframes_;
  s.keyframes_seeded = keyframes_seeded_;
  s.depth_maps = depth_maps_;
  s.depth_requests_dropped = int(depth_queue_.dropped());
  s.late_depth_maps = late_;
  s.blocking_depth_requests = blocking_;
  s.mapper = mapper_.stats();
  s.replayed_frames = s.mapper.replayed_frames;
  s.replay_frames_missed = replay_missed_;
  std::lock_guard<std::mutex> timing_lock(timing_mutex_);
  s.inference_ms = inference_ms_;
  s.map_wait_ms = map_wait_ms_;
  s.depth_failures = depth_failures_;
  s.first_depth_failure = first_depth_failure_;
  return s;
}

}  // namespace cnnsvo::pipeline
