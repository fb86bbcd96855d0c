// The pipeline's bounded queue: capacity, both full policies, close, many producers and
// consumers. Built with ThreadSanitizer when CNNSVO_TSAN is on (test/CMakeLists.txt).
#include <gtest/gtest.h>

#include <algorithm>
#include <atomic>
#include <cstdio>
#include <cstdlib>
#include <future>
#include <cmath>
#include <chrono>
#include <numeric>
#include <mutex>
#include <map>
#include <thread>
#include <vector>

#include "cnnsvo/pipeline/bounded_queue.hpp"

using cnnsvo::pipeline::BoundedQueue;
using cnnsvo::pipeline::FullPolicy;
using cnnsvo::pipeline::PushResult;

TEST(BoundedQueue, DropOldestKeepsTheNewestAndCountsTheDropped) {
  BoundedQueue<int> q(3, FullPolicy::DropOldest);
  for (int i = 0; i < 3; ++i) EXPECT_EQ(q.push(i), PushResult::Pushed);
  std::optional<int> dropped;
  EXPECT_EQ(q.push(3, &dropped), PushResult::PushedDroppingOldest);
  EXPECT_EQ(dropped, 0) << "the caller gets the dropped item back";
  EXPECT_EQ(q.push(4), PushResult::PushedDroppingOldest);
  EXPECT_EQ(q.size(), 3u);
  EXPECT_EQ(q.dropped(), 2u);
  for (int want : {2, 3, 4}) EXPECT_EQ(q.pop(), want);
  EXPECT_FALSE(q.tryPop().has_value());
  EXPECT_THROW(BoundedQueue<int>(0, FullPolicy::Block), std::invalid_argument);
}

TEST(BoundedQueue, BlockMakesTheProducerWaitForRoom) {
  BoundedQueue<int> q(2, FullPolicy::Block);
  q.push(0);
  q.push(1);
  std::atomic<bool> third_pushed{false};
  std::thread producer([&] {
    q.push(2);  // blocks: the queue is full
    third_pushed = true;
  });
  std::this_thread::sleep_for(std::chrono::milliseconds(50));
  EXPECT_FALSE(third_pushed.load()) << "a full Block queue must not accept a third item";
  EXPECT_EQ(q.pop(), 0);
  producer.join();
  EXPECT_TRUE(third_pushed.load());
  EXPECT_EQ(q.dropped(), 0u);
  EXPECT_EQ(q.pop(), 1);
  EXPECT_EQ(q.pop(), 2);
}

TEST(BoundedQueue, CloseRefusesPushesDrainsAndWakesEveryone) {
  BoundedQueue<int> q(1, FullPolicy::Block);
  q.push(7);
  std::thread blocked_producer([&] { EXPECT_EQ(q.push(8), PushResult::Closed); });
  BoundedQueue<int> empty(4, FullPolicy::Block);
  std::thread blocked_consumer([&] { EXPECT_FALSE(empty.pop().has_value()); });
  std::this_thread::sleep_for(std::chrono::milliseconds(30));
  q.close();
  empty.close();
  blocked_producer.join();
  blocked_consumer.join();
  EXPECT_EQ(q.pop(), 7) << "what was queued before close is still delivered";
  EXPECT_FALSE(q.pop().has_value());
  EXPECT_EQ(q.push(9), PushResult::Closed);
  EXPECT_TRUE(q.closed());
}

TEST(BoundedQueue, ManyProducersAndConsumersDeliverEveryItemExactlyOnce) {
  constexpr int kProducers = 4, kConsumers = 3, kPerProducer = 5000;
  BoundedQueue<int> q(16, FullPolicy::Block);
  std::vector<std::atomic<int>> seen(kProducers * kPerProducer);
  std::vector<std::thread> threads;
  for (int c = 0; c < kConsumers; ++c)
    threads.emplace_back([&] {
      while (auto v = q.pop()) seen[size_t(*v)].fetch_add(1);
    });
  std::vector<std::thread> producers;
  for (int p = 0; p < kProducers; ++p)
    producers.emplace_back([&, p] {
      for (int i = 0; i < kPerProducer; ++i) ASSERT_EQ(q.push(p * kPerProducer + i), PushResult::Pushed);
    });
  for (auto& t : producers) t.join();
  q.close();
  for (auto& t : threads) t.join();
  for (size_t i = 0; i < seen.size(); ++i) ASSERT_EQ(seen[i].load(), 1) << "item " << i;
}

// ---------------------------------------------------------------- the system

#include "cnnsvo/depth/depth_predictor.hpp"
#include "cnnsvo/depth/simulated_depth.hpp"
#include "cnnsvo/eval/alignment.hpp"
#include "cnnsvo/error.hpp"
#include "cnnsvo/mapping/vo_run.hpp"
#include "cnnsvo/pipeline/system.hpp"
#include "rendered_drive.hpp"

namespace {

using namespace cnnsvo;

// After every lost frame, one of the next three is tracked again (within the run).
void expectRecoveries(const std::vector<tracking::FrameReport>& reports) {
  for (size_t i = 0; i + 3 < reports.size(); ++i) {
    if (reports[i].result != tracking::FrameResult::Failure) continue;
    bool recovered = false;
    for (size_t j = i + 1; j <= i + 3; ++j) recovered |= reports[j].result != tracking::FrameResult::Failure;
    EXPECT_TRUE(recovered) << "lost at frame " << i << " and not recovered within 3 frames";
  }
}

using Drive = test::RenderedDrive;

// The curves drive at 10 m/s, full KITTI size, rendered once per length.
const Drive& drive(int frames) {
  static std::map<int, Drive> drives;
  static std::mutex mutex;
  std::lock_guard<std::mutex> lock(mutex);
  auto it = drives.find(frames);
  if (it != drives.end()) return it->second;
  return drives.emplace(frames, test::renderDrive(frames)).first->second;
}


// The simulated network, made slow: every prediction waits `delay_ms` first.
class SlowPredictor : public depth::SimulatedDepthPredictor {
 public:
  explicit SlowPredictor(int delay_ms) : delay_ms_(delay_ms) {}
  cv::Mat predict(const cv::Mat& image, const geometry::PinholeCamera& camera,
                  const depth::FrameContext& frame) override {
    std::this_thread::sleep_for(std::chrono::milliseconds(delay_ms_));
    return SimulatedDepthPredictor::predict(image, camera, frame);
  }

 private:
  int delay_ms_;
};

// Fails on frames whose index is 3 mod 5 (never frames 0 and 1: the first map needs them), as
// a network backend fails on a bad frame.
class FailingPredictor : public depth::SimulatedDepthPredictor {
 public:
  cv::Mat predict(const cv::Mat& image, const geometry::PinholeCamera& camera,
                  const depth::FrameContext& frame) override {
    if (frame.frame_index % 5 == 3) {
      ++failures;
      throw InputError(frame.source, "frame " + std::to_string(frame.frame_index), "a frame the test accepts");
    }
    return SimulatedDepthPredictor::predict(image, camera, frame);
  }
  static inline std::atomic<int> failures{0};
};

// The simulated network, slow (50 ms), counting the predictions whose context holds the depth
// -1 (a buffer the caller overwrote after addImage).
class PoisonCountingPredictor : public depth::SimulatedDepthPredictor {
 public:
  cv::Mat predict(const cv::Mat& image, const geometry::PinholeCamera& camera,
                  const depth::FrameContext& frame) override {
    std::this_thread::sleep_for(std::chrono::milliseconds(50));
    ++predictions;
    if (cv::countNonZero(frame.ground_truth_depth == -1.f) > 0) ++poisoned;
    return SimulatedDepthPredictor::predict(image, camera, frame);
  }
  static inline std::atomic<int> poisoned{0}, predictions{0};
};

// Answers its third prediction (a keyframe's, after the first map's two) with a depth map of
// the wrong size, as a broken backend might.
class WrongSizePredictor : public depth::SimulatedDepthPredictor {
 public:
  cv::Mat predict(const cv::Mat& image, const geometry::PinholeCamera& camera,
                  const depth::FrameContext& frame) override {
    // Predictions 3, 4 and 5: 1x1, one column short, one row short.
    const int call = ++calls_;
    if (call == 3) return cv::Mat(1, 1, CV_32FC1, cv::Scalar(5.f));
    if (call == 4) return cv::Mat(camera.height(), camera.width() - 1, CV_32FC1, cv::Scalar(5.f));
    if (call == 5) return cv::Mat(camera.height() - 1, camera.width(), CV_32FC1, cv::Scalar(5.f));
    return SimulatedDepthPredictor::predict(image, camera, frame);
  }

 private:
  std::atomic<int> calls_{0};
};

// Fails its second prediction: the first map's second keyframe's (the first is frame 0's,
// which the tracker needs).
class FailsTheSecondPredictionPredictor : public depth::SimulatedDepthPredictor {
 public:
  cv::Mat predict(const cv::Mat& image, const geometry::PinholeCamera& camera,
                  const depth::FrameContext& frame) override {
    if (++calls_ == 2) throw InputError(frame.source, "frame " + std::to_string(frame.frame_index), "a frame the test accepts");
    return SimulatedDepthPredictor::predict(image, camera, frame);
  }

 private:
  std::atomic<int> calls_{0};
};

const std::size_t kDefaultQueue = pipeline::SystemOptions{}.mapper_queue_capacity;

struct SystemRun {
  std::vector<tracking::FrameReport> reports;
  pipeline::SystemStats stats;
  double ate_fraction = 0;      // every frame, Sim3, over the path length
  double kf_ate_fraction = 0;   // the map's keyframes at the end, Sim3, over the path length
  double kf_scale = 0;          // that alignment's scale
  std::vector<geometry::Vec3> keyframe_positions;
};

SystemRun runSystem(bool synchronous, std::unique_ptr<depth::DepthPredictor> predictor,
                    std::size_t mapper_queue_capacity = pipeline::SystemOptions{}.mapper_queue_capacity, int frames = 40,
                    pipeline::SystemOptions o = {}) {
  const Drive& d = drive(frames);
  o.synchronous = synchronous;
  o.mapper_queue_capacity = mapper_queue_capacity;
  pipeline::System system(std::make_shared<geometry::PinholeCamera>(d.options.camera), o,
                          std::move(predictor));
  SystemRun r;
  for (int i = 0; i < frames; ++i)
    r.reports.push_back(system.addImage(d.frames[size_t(i)].image, 0.1 * i,
                                        depth::FrameContext{i, d.frames[size_t(i)].depth, {}, "drive", {}, {}}));
  system.finish();
  r.stats = system.stats();

  auto truth = [&](size_t i) { return (d.options.poses[0].inverse() * d.options.poses[i]).translation(); };
  std::vector<geometry::Vec3> est, ref, kf_est, kf_ref;
  double path = 0;
  for (size_t i = 0; i < r.reports.size(); ++i) {
    est.push_back(r.reports[i].T_world_cam.translation());
    ref.push_back(truth(i));
    if (i) path += (ref[i] - ref[i - 1]).norm();
  }
  r.ate_fraction = eval::alignedPositionError(est, ref, true).rmse / path;
  for (const auto& kf : system.map().keyframes()) {  // frame ids count the images from 0
    kf_est.push_back(kf->T_world_cam().translation());
    kf_ref.push_back(truth(size_t(kf->id())));
  }
  r.keyframe_positions = kf_est;
  if (kf_est.size() >= 3) {
    const eval::PositionError e = eval::alignedPositionError(kf_est, kf_ref, true);
    r.kf_ate_fraction = e.rmse / path;
    r.kf_scale = e.alignment.scale;
  }
  return r;
}

}  // namespace

TEST(System, SynchronousRunsAreIdenticalAndTrackEveryFrame) {
  const SystemRun a = runSystem(true, std::make_unique<depth::SimulatedDepthPredictor>());
  const SystemRun b = runSystem(true, std::make_unique<depth::SimulatedDepthPredictor>());
  ASSERT_EQ(a.reports.size(), 40u);
  for (size_t i = 0; i < a.reports.size(); ++i) {
    EXPECT_NE(a.reports[i].result, tracking::FrameResult::Failure) << "frame " << i;
    EXPECT_EQ(a.reports[i].T_world_cam.matrix(), b.reports[i].T_world_cam.matrix()) << "frame " << i;
  }
  EXPECT_EQ(a.stats.keyframes_seeded, a.stats.keyframes);
  EXPECT_EQ(a.stats.depth_maps, a.stats.keyframes) << "every keyframe got its depth map";
  EXPECT_LT(a.ate_fraction, 0.005);
}

// Single-threaded, long: not part of the ThreadSanitizer build.
#ifndef CNNSVO_UNDER_TSAN
TEST(System, SynchronousHundredFramesKeepTheTruePriorScaleAndRepeat) {
  // Issue 7's end-to-end check: 100 frames (99 m of curves), synchronous, the simulated network
  // without its global scale error (its smooth and per-pixel errors kept), so the map must come
  // out at the true scale. Keyframes of the map at the end, Sim3 aligned to the truth.
  depth::SimulatedDepthOptions unbiased;
  unbiased.scale = 1.0;
  const SystemRun a = runSystem(true, std::make_unique<depth::SimulatedDepthPredictor>(unbiased), kDefaultQueue, 100);
  const SystemRun b = runSystem(true, std::make_unique<depth::SimulatedDepthPredictor>(unbiased), kDefaultQueue, 100);
  ASSERT_EQ(a.reports.size(), 100u);
  std::printf("measured: %zu keyframes, keyframe ATE %.4f %% of the path, scale %.4f\n",
              a.keyframe_positions.size(), 100 * a.kf_ate_fraction, a.kf_scale);
  EXPECT_GE(a.keyframe_positions.size(), 10u);
  EXPECT_LT(a.kf_ate_fraction, 0.01) << "keyframe ATE under 1 % of the path";
  EXPECT_NEAR(a.kf_scale, 1.0, 0.05) << "scale within 5 % of 1";
  ASSERT_EQ(a.keyframe_positions.size(), b.keyframe_positions.size());
  for (size_t i = 0; i < a.keyframe_positions.size(); ++i)
    EXPECT_EQ(a.keyframe_positions[i], b.keyframe_positions[i]) << "keyframe " << i;
  for (size_t i = 0; i < a.reports.size(); ++i)
    EXPECT_EQ(a.reports[i].T_world_cam.matrix(), b.reports[i].T_world_cam.matrix()) << "frame " << i;
}
#endif

TEST(System, PureSvoNeedsNoDepthAtAll) {
  // SVO's KLT + homography first map and SVO's seed prior: the predictor is never asked; the
  // map has an arbitrary scale (median depth 1), so only Sim3 alignment compares it.
  pipeline::SystemOptions o;
  o.prior = mapping::PriorKind::Svo;
  o.initialisation = tracking::Initialisation::KltHomography;
  FailingPredictor::failures = 0;
  const SystemRun r = runSystem(true, std::make_unique<FailingPredictor>(), kDefaultQueue, 40, o);
  EXPECT_TRUE(r.stats.inference_ms.empty());
  EXPECT_EQ(r.stats.depth_failures, 0);
  EXPECT_EQ(r.stats.depth_maps, 0);
  EXPECT_EQ(r.stats.keyframes_seeded, r.stats.keyframes);
  EXPECT_EQ(FailingPredictor::failures.load(), 0);
  int lost = 0;
  for (const auto& rep : r.reports) lost += rep.result == tracking::FrameResult::Failure;
  std::printf("measured: %d frames lost, %zu keyframes, keyframe ATE %.3f %% of the path, scale %.2f\n", lost,
              r.keyframe_positions.size(), 100 * r.kf_ate_fraction, r.kf_scale);
  EXPECT_LE(lost, 2);
  EXPECT_GE(r.keyframe_positions.size(), 10u);
  EXPECT_LT(r.kf_ate_fraction, 0.01);
  EXPECT_GT(r.kf_scale, 5.0) << "median depth 1 against a street 10-40 m deep";
  // The CNN prior cannot seed a map of arbitrary scale: refused before anything runs.
  pipeline::SystemOptions bad;
  bad.initialisation = tracking::Initialisation::KltHomography;
  EXPECT_THROW(runSystem(true, std::make_unique<depth::SimulatedDepthPredictor>(), kDefaultQueue, 40, bad), InputError);
}

TEST(System, AThreadedKltStartReplaysNoFrameOfUnknownPose) {
  // While SVO's KLT start waits for its second view, the frames keep the first frame's pose as
  // a placeholder. They were once handed to the mapper as tracked frames, and the threaded
  // mapper replayed them to the first keyframe's seeds: measurements without a baseline. With
  // the SVO prior no depth map is late, so a threaded run replays nothing at all.
  pipeline::SystemOptions o;
  o.prior = mapping::PriorKind::Svo;
  o.initialisation = tracking::Initialisation::KltHomography;
  const SystemRun r = runSystem(false, std::make_unique<depth::SimulatedDepthPredictor>(), kDefaultQueue, 40, o);
  ASSERT_GE(r.stats.keyframes, 3);
  EXPECT_EQ(r.stats.replayed_frames, 0);
  EXPECT_EQ(r.stats.mapper.depth_before_keyframe, 0);
}

TEST(System, AFailedPredictionCostsItsKeyframeOnlyTheCnnPrior) {
  FailingPredictor::failures = 0;
  const SystemRun r = runSystem(true, std::make_unique<FailingPredictor>());
  ASSERT_EQ(r.reports.size(), 40u);
  for (size_t i = 0; i < r.reports.size(); ++i)
    EXPECT_NE(r.reports[i].result, tracking::FrameResult::Failure) << "frame " << i;
  EXPECT_GT(r.stats.depth_failures, 0);
  EXPECT_EQ(r.stats.depth_failures, FailingPredictor::failures.load());
  EXPECT_NE(r.stats.first_depth_failure.find("a frame the test accepts"), std::string::npos)
      << r.stats.first_depth_failure;
  EXPECT_EQ(r.stats.keyframes_seeded, r.stats.keyframes) << "failed keyframes are seeded with the SVO prior";
  EXPECT_EQ(r.stats.depth_maps, r.stats.keyframes - r.stats.depth_failures) << "only the others from a depth map";
  EXPECT_EQ(int(r.stats.inference_ms.size()) + r.stats.depth_failures, r.stats.keyframes)
      << "one prediction per keyframe in the synchronous flow, each timed or counted as failed";
  EXPECT_LT(r.ate_fraction, 0.01);
}

TEST(System, ThreadedRunTracksAndLosesNoKeyframe) {
  const SystemRun r = runSystem(false, std::make_unique<depth::SimulatedDepthPredictor>());
  // Measured: 35-40 of 40 frames tracked on the loaded 2-core machine, the others lost for one
  // frame each and relocalised (the synchronous run loses none; docs/BENCHMARKS.md).
  int tracked = 0;
  for (const auto& rep : r.reports) tracked += rep.result != tracking::FrameResult::Failure;
  EXPECT_GE(tracked, 28);
  for (size_t i = 0; i < 3; ++i)
    EXPECT_NE(r.reports[i].result, tracking::FrameResult::Failure) << "the first map, frame " << i;
  expectRecoveries(r.reports);
  EXPECT_EQ(r.stats.frames, 40);
  // Every keyframe was seeded: with its depth map, or with the SVO prior when its request was
  // dropped (counted).
  EXPECT_EQ(r.stats.keyframes_seeded, r.stats.keyframes);
  // The tracker waits for the first map's two depth maps, so those two are never late.
  EXPECT_GE(r.stats.depth_maps, 2);
  EXPECT_LE(r.stats.late_depth_maps, r.stats.depth_maps - 2);
  // The simulated network answers in milliseconds, yet no depth map overtook its keyframe.
  EXPECT_EQ(r.stats.mapper.depth_before_keyframe, 0);
  EXPECT_GT(r.stats.mapper.seeds_converged, 100);
  // No accuracy bound here: how far the threaded run drifts depends on how the threads
  // interleave on the machine (its ATE over all frames, extrapolated ones included: under 2 % in
  // the runs here, 5.1 % once under ThreadSanitizer); the synchronous test bounds the accuracy
  // of the same stages.
}

TEST(System, AThreadedRunWithASmallMapRemovesKeyframesWhileTheMapperWorks) {
  // A map of 4 keyframes: the tracker removes one at nearly every frame while the mapper's
  // depth filter and BA hold their own references to it (as the default 100 does on a long
  // drive). The run completes (under ThreadSanitizer too, as tsan.System.*), the map holds 4,
  // every keyframe was seeded, and the run's keyframe trajectory has every one of them.
  const Drive& d = drive(40);
  pipeline::SystemOptions o;
  o.synchronous = false;
  o.parameters.max_n_kfs = 4;
  pipeline::System system(std::make_shared<geometry::PinholeCamera>(d.options.camera), o,
                          std::make_unique<depth::SimulatedDepthPredictor>());
  int tracked = 0;
  for (int i = 0; i < 40; ++i)
    tracked += system.addImage(d.frames[size_t(i)].image, 0.1 * i,
                               depth::FrameContext{i, d.frames[size_t(i)].depth, {}, "drive", {}, {}})
                   .result != tracking::FrameResult::Failure;
  system.finish();
  const pipeline::SystemStats stats = system.stats();
  EXPECT_GE(tracked, 28);
  EXPECT_GT(stats.keyframes, 12);
  EXPECT_EQ(system.map().size(), 4u);
  EXPECT_EQ(stats.keyframes_seeded, stats.keyframes);
  const auto poses = mapping::keyframePoses(system.map());
  EXPECT_EQ(int(poses.size()), stats.keyframes);
  for (size_t i = 1; i < poses.size(); ++i) EXPECT_LT(poses[i - 1].frame, poses[i].frame) << "each keyframe once";
  // map.ply's points: those that left with the removed keyframes as well as the map's own (the
  // map's alone were once all it held: the last 4 keyframes' points).
  const auto points = mapping::mapPointPositions(system.map());
  EXPECT_EQ(points.size(), system.map().retiredPoints().size() + system.map().points().size());
  EXPECT_GT(system.map().retiredPoints().size(), system.map().points().size());
  for (const auto& p : points) EXPECT_TRUE(p.allFinite());
}

TEST(System, TheFirstMapIsCompleteWhenItsSecondKeyframesFrameReturns) {
  // The threaded tracker waits for the first map (both keyframes' depth maps applied by the
  // mapper) before it goes on; with a network 150 ms slow, a tracker that went on would return
  // from the second keyframe's frame with at most one depth map applied.
  const Drive& d = drive(40);
  pipeline::SystemOptions o;
  o.synchronous = false;
  pipeline::System system(std::make_shared<geometry::PinholeCamera>(d.options.camera), o,
                          std::make_unique<SlowPredictor>(150));
  int i = 0;
  for (; i < 10 && system.stats().keyframes < 2; ++i)
    system.addImage(d.frames[size_t(i)].image, 0.1 * i,
                    depth::FrameContext{i, d.frames[size_t(i)].depth, {}, "drive", {}, {}});
  const pipeline::SystemStats at_return = system.stats();
  system.finish();
  ASSERT_EQ(at_return.keyframes, 2) << "the second keyframe within 10 frames";
  EXPECT_EQ(at_return.depth_maps, 2) << "frame " << i - 1;
  EXPECT_EQ(at_return.blocking_depth_requests, 2) << "both computed for the tracker";
}

// The simulated network, held back after its first two predictions (the first map's keyframes,
// which the tracker waits for) until the test opens it (or 120 s pass, so a lost frame's blocking
// request cannot hang the test; counted); records the frames it predicted after them.
class GatedPredictor : public depth::SimulatedDepthPredictor {
 public:
  explicit GatedPredictor(std::shared_future<void> gate) : gate_(std::move(gate)) {}
  cv::Mat predict(const cv::Mat& image, const geometry::PinholeCamera& camera,
                  const depth::FrameContext& frame) override {
    if (++calls_ > 2) {
      if (gate_.wait_for(std::chrono::seconds(120)) == std::future_status::timeout) ++timeouts;
      predicted.push_back(frame.frame_index);  // the worker's thread alone, once the map is made
    }
    return SimulatedDepthPredictor::predict(image, camera, frame);
  }
  static inline std::vector<int> predicted;
  static inline std::atomic<int> timeouts{0};

 private:
  std::shared_future<void> gate_;
  std::atomic<int> calls_{0};
};

// A threaded system over `d` whose network (GatedPredictor) is held back until open(), with a
// depth queue of 64: every keyframe's request waits, none is dropped for room. The gate opens
// when the object goes, whatever failed before, so that the worker does not wait out its 120 s.
class GatedSystem {
 public:
  GatedSystem(const Drive& d, std::size_t replay_frames) : d_(d) {
    GatedPredictor::predicted.clear();
    GatedPredictor::timeouts = 0;
    pipeline::SystemOptions o;
    o.synchronous = false;
    o.depth_queue_capacity = 64;
    o.replay_frames = replay_frames;
    system_ = std::make_unique<pipeline::System>(std::make_shared<geometry::PinholeCamera>(d.options.camera), o,
                                                 std::make_unique<GatedPredictor>(gate_.get_future().share()));
  }
  ~GatedSystem() {
    open();
    system_.reset();
  }
  pipeline::System& system() { return *system_; }
  void open() {
    if (!opened_) gate_.set_value();
    opened_ = true;
  }
  // Tracks frames 0 .. n-1: the first one not tracked (or not numbered by its index), -1 for none.
  int track(int n) {
    for (int i = 0; i < n; ++i) {
      const auto report = system_->addImage(d_.frames[size_t(i)].image, 0.1 * i,
                                            depth::FrameContext{i, d_.frames[size_t(i)].depth, {}, "drive", {}, {}});
      if (report.frame_id != i || report.result == tracking::FrameResult::Failure) return i;
    }
    return -1;
  }

 private:
  const Drive& d_;
  std::promise<void> gate_;
  bool opened_ = false;
  std::unique_ptr<pipeline::System> system_;
};

TEST(System, ALateDepthMapReplaysEveryFrameTrackedAfterItsKeyframe) {
  // The network is held back for 10 frames (the first map alone carries tracking that far),
  // then every depth map comes at once: each one's seeds are updated by the frames tracked
  // after its keyframe, the last replay_frames of them, not by its keyframe itself or by
  // frames before it; the older ones are counted as missed.
  const std::size_t replay_frames = 5;  // the last 5 of them
  GatedSystem gated(drive(20), replay_frames);
  const int n = 10;
  const int lost = gated.track(n);
  gated.open();
  gated.system().finish();
  ASSERT_EQ(lost, -1) << "frame " << lost << " not tracked (or not numbered by its index)";
  ASSERT_EQ(GatedPredictor::timeouts, 0) << "the gate opened by itself: depth maps came before the frames";
  const pipeline::SystemStats s = gated.system().stats();
  int expected = 0, missed = 0, late = 0;
  for (const int k : GatedPredictor::predicted) {
    expected += std::min(n - 1 - k, int(replay_frames));
    missed += std::max(n - 1 - k - int(replay_frames), 0);  // older than the last 5: counted
    late += k < n - 1;
  }
  ASSERT_GE(late, 2) << "keyframes beyond the first map whose depth came late";
  ASSERT_GT(missed, 0) << "a depth map later than the replay window";
  EXPECT_EQ(s.depth_requests_dropped, 0);
  EXPECT_EQ(s.late_depth_maps, late);
  EXPECT_EQ(s.replayed_frames, expected);
  EXPECT_EQ(s.replay_frames_missed, missed);
}

TEST(System, AStopSeedsTheQueuedKeyframesWithoutRunningTheirPredictions) {
  // Ctrl-C once the worker is held in one prediction and more keyframes wait behind it: those
  // are seeded with the SVO prior at once (they were run one by one before the program could
  // end, seconds each on lavapipe); the one in hand finishes. Every keyframe is seeded.
  GatedSystem gated(drive(20), pipeline::SystemOptions{}.replay_frames);
  pipeline::System& system = gated.system();
  const int lost = gated.track(8);
  const pipeline::SystemStats before = system.stats();
  system.skipQueuedDepth();
  gated.open();
  system.finish();
  ASSERT_EQ(lost, -1) << "frame " << lost << " lost (a blocking request would wait at the gate)";
  ASSERT_EQ(GatedPredictor::timeouts, 0);
  const pipeline::SystemStats s = system.stats();
  EXPECT_EQ(before.depth_requests_dropped, 0);
  EXPECT_LE(GatedPredictor::predicted.size(), 1u) << "only the prediction in hand ran after the first map";
  EXPECT_GE(s.depth_requests_dropped, 2) << "keyframes waited behind it";
  EXPECT_EQ(s.depth_maps, 2 + int(GatedPredictor::predicted.size()));
  EXPECT_EQ(s.keyframes_seeded, s.keyframes);
  EXPECT_EQ(s.depth_maps + s.depth_requests_dropped, s.keyframes);
}

TEST(System, AnInstantDepthMapDoesNotOvertakeItsKeyframe) {
  // The ground truth as the depth prior comes back at once: the worker's depth event for a
  // keyframe was once queued while the tracker was still finishing the frame, before the
  // keyframe's own event, so the mapper made its seeds before the keyframe's BA and before it
  // measured the older seeds. The mapper counts every depth map that comes first.
  const SystemRun r = runSystem(false, depth::makeGroundTruthDepth());
  EXPECT_EQ(r.stats.keyframes_seeded, r.stats.keyframes);
  EXPECT_GT(r.stats.keyframes, 5);
  EXPECT_EQ(r.stats.mapper.depth_before_keyframe, 0);
}

TEST(System, ASlowNetworkDoesNotStopTrackingAndLateDepthIsReplayed) {
  // 300 ms per depth map against about 30 ms of tracking per frame: requests pile up, the
  // oldest are dropped (DropOldest), the ones served arrive after later frames.
  const SystemRun r = runSystem(false, std::make_unique<SlowPredictor>(300));
  // With a keyframe on nearly every frame and a tenth of them getting depth in time, the map
  // grows slowly: a few frames may be lost and relocalised, tracking goes on.
  int tracked = 0;
  for (const auto& rep : r.reports) tracked += rep.result != tracking::FrameResult::Failure;
  EXPECT_GE(tracked, 28);
  expectRecoveries(r.reports);
  EXPECT_GE(r.stats.depth_requests_dropped, 1);
  EXPECT_GE(r.stats.late_depth_maps, 1);
  EXPECT_GE(r.stats.replayed_frames, 1);
  EXPECT_EQ(r.stats.keyframes_seeded, r.stats.keyframes);
  EXPECT_GE(r.stats.depth_maps, 2) << "the first map's two keyframes waited for theirs";
  EXPECT_EQ(r.stats.depth_maps, r.stats.keyframes - r.stats.depth_requests_dropped)
      << "a keyframe whose request was dropped is seeded without a depth map, every other one with";
  // The first frame and the second keyframe (the first map) waited for the network; so does
  // each re-seeding after a loss.
  int losses = 0;
  for (const auto& rep : r.reports) losses += rep.result == tracking::FrameResult::Failure;
  EXPECT_LE(r.stats.blocking_depth_requests, 2 + losses);
}


TEST(System, FullQueuesSlowTheProducersDownWithoutDeadlock) {
  // A mapper queue of one event and a slow network: the tracker, the depth worker and the mapper
  // all wait on each other's queues; none may wait while holding the map (a watchdog fails the
  // test instead of hanging it).
  auto run = std::async(std::launch::async, [] {
    return runSystem(false, std::make_unique<SlowPredictor>(40), /*mapper_queue_capacity=*/1);
  });
  if (run.wait_for(std::chrono::seconds(300)) != std::future_status::ready) {
    ADD_FAILURE() << "the threaded system did not finish: deadlock";
    std::_Exit(1);
  }
  const SystemRun r = run.get();
  EXPECT_EQ(r.stats.frames, 40);
  EXPECT_EQ(r.stats.keyframes_seeded, r.stats.keyframes);
}

TEST(System, ADepthMapOfTheWrongSizeIsAFailedPredictionInBothModes) {
  // The map once reached the mapper, whose InputError ended the threaded process
  // (std::terminate) and the synchronous run; it is a failed prediction now: counted, named,
  // and its keyframe seeded with the SVO prior.
  for (const bool synchronous : {true, false}) {
    SCOPED_TRACE(synchronous ? "synchronous" : "threaded");
    const SystemRun r = runSystem(synchronous, std::make_unique<WrongSizePredictor>(), kDefaultQueue, 20);
    ASSERT_EQ(r.reports.size(), 20u);
    EXPECT_EQ(r.stats.depth_failures, 3) << "each dimension checked";
    EXPECT_NE(r.stats.first_depth_failure.find("CV_32FC1 of 1241x376"), std::string::npos)
        << r.stats.first_depth_failure;
    EXPECT_EQ(r.stats.keyframes_seeded, r.stats.keyframes);
  }
}

TEST(System, AFailedPredictionForTheFirstMapsSecondKeyframeCostsOnlyItsPrior) {
  // The threaded system waits for the second keyframe's depth (the first map); its failure
  // escaped addImage there, with the keyframe's events left unsent. As in synchronous mode,
  // the keyframe now takes the SVO prior and the run goes on.
  for (const bool synchronous : {true, false}) {
    SCOPED_TRACE(synchronous ? "synchronous" : "threaded");
    SystemRun r;
    ASSERT_NO_THROW(r = runSystem(synchronous, std::make_unique<FailsTheSecondPredictionPredictor>(), kDefaultQueue, 20));
    EXPECT_GE(r.stats.keyframes, 2);
    EXPECT_EQ(r.stats.depth_failures, 1);
    EXPECT_EQ(r.stats.keyframes_seeded, r.stats.keyframes) << "every keyframe seeded, the failed ones with the SVO prior";
    // The others from their depth maps, but for those the network was too far behind to serve
    // (threaded: the first map's wait lets requests pile up).
    EXPECT_EQ(r.stats.depth_maps, r.stats.keyframes - 1 - r.stats.depth_requests_dropped);
    EXPECT_NE(r.reports[1].result, tracking::FrameResult::Failure);
  }
}

TEST(System, TheCallersContextBuffersMayBeReusedAtOnce) {
  // The depth worker reads a keyframe's context (here the simulated network's ground truth)
  // later, on its own thread; the caller may overwrite its buffer as soon as addImage returns
  // (here with -1, a depth no drive has). The system keeps its own copy: the network never
  // reads the overwritten buffer.
  const Drive& d = drive(20);
  pipeline::SystemOptions o;
  PoisonCountingPredictor::poisoned = 0;
  PoisonCountingPredictor::predictions = 0;
  pipeline::System system(std::make_shared<geometry::PinholeCamera>(d.options.camera), o,
                          std::make_unique<PoisonCountingPredictor>());
  std::vector<cv::Mat> buffers(20);
  for (int i = 0; i < 20; ++i) {
    d.frames[size_t(i)].depth.copyTo(buffers[size_t(i)]);
    system.addImage(d.frames[size_t(i)].image, 0.1 * i, depth::FrameContext{i, buffers[size_t(i)], {}, "drive", {}, {}});
    buffers[size_t(i)].setTo(-1.f);
  }
  system.finish();
  EXPECT_GE(PoisonCountingPredictor::predictions.load(), 3);
  EXPECT_EQ(PoisonCountingPredictor::poisoned.load(), 0) << "predictions that read an overwritten buffer";
}

TEST(System, DestroyedMidRunWithoutFinishItStopsItsThreads) {
  // A caller that stops early (an exception, Ctrl-C) destroys the system without finish():
  // the threads must stop without draining everything and without hanging (a watchdog fails
  // the test instead), with a slow network still working on a keyframe.
  const Drive& d = drive(20);
  auto run = std::async(std::launch::async, [&] {
    pipeline::System system(std::make_shared<geometry::PinholeCamera>(d.options.camera), pipeline::SystemOptions{},
                            std::make_unique<SlowPredictor>(200));
    for (int i = 0; i < 12; ++i)
      system.addImage(d.frames[size_t(i)].image, 0.1 * i, depth::FrameContext{i, d.frames[size_t(i)].depth, {}, "drive", {}, {}});
    return system.stats().frames;
  });
  if (run.wait_for(std::chrono::seconds(120)) != std::future_status::ready) {
    ADD_FAILURE() << "the system's destructor did not return: a thread hangs";
    std::_Exit(1);
  }
  EXPECT_EQ(run.get(), 12);
}
