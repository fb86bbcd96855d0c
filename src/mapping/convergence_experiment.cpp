#include "cnnsvo/mapping/convergence_experiment.hpp"

#include <algorithm>
#include <cmath>
#include <functional>
#include <limits>
#include <map>
#include <memory>
#include <optional>
#include <string>

#include "cnnsvo/error.hpp"
#include "cnnsvo/statistics.hpp"
#include "cnnsvo/tracking/feature_alignment.hpp"

namespace cnnsvo::mapping {

namespace {

// What one prior gathers over all reference keyframes.
struct Tally {
  int seeds = 0, converged = 0;
  std::vector<int> histogram;
  std::vector<double> updates, errors, truths, sigmas;  // per converged seed
  std::vector<int> curve_seeds;
  std::vector<double> curve_error, curve_sigma;
  explicit Tally(int updates_max)
      : histogram(size_t(updates_max), 0),
        curve_seeds(size_t(updates_max) + 1, 0),
        curve_error(size_t(updates_max) + 1, 0.0),
        curve_sigma(size_t(updates_max) + 1, 0.0) {}
};

void checkFrame(const ConvergenceFrame& f, const geometry::PinholeCamera& camera, int index, bool reference) {
  const std::string source = "frame " + std::to_string(index);
  const std::string size = std::to_string(camera.width()) + "x" + std::to_string(camera.height());
  if (f.image.type() != CV_8UC1 || f.image.cols != camera.width() || f.image.rows != camera.height())
    throw InputError(source, "image", "an 8-bit grey image of " + size);
  if (!reference) return;
  if (f.depth_gt.type() != CV_32FC1 || f.depth_gt.cols != camera.width() || f.depth_gt.rows != camera.height())
    throw InputError(source, "ground-truth depth", "a CV_32FC1 depth map of " + size);
  if (f.depth_prior.type() != CV_32FC1 || f.depth_prior.cols != camera.width() ||
      f.depth_prior.rows != camera.height())
    throw InputError(source, "depth prior", "a CV_32FC1 depth map of " + size + " for the CNN prior");
}

// The keyframe's scene depth as the frame handler passes it (median and half the minimum of its
// points' depths, map::Frame::sceneDepth), here of the ground truth at the corners the tracker
// would hold there: the filter's seed detector on the keyframe. The minimum over every pixel would
// be the road at the image's bottom corners, nearer than any tracked point, and loosen the
// absolute convergence test (z_range = 1 / d_min) beyond what the mapper applies.
// Empty where no corner has a ground-truth depth.
std::optional<std::pair<double, double>> sceneDepth(const map::Frame& keyframe, const cv::Mat& depth_gt,
                                                    const DepthFilterOptions& filter) {
  const image::DetectorOptions d = seedDetectorOptions(filter);
  const image::FeatureGrid grid(depth_gt.cols, depth_gt.rows, d.cell_size);
  std::vector<double> z;
  for (const image::Corner& c : image::detectFeatures(keyframe.pyramid(), d, grid)) {
    const float depth = depth_gt.at<float>(int(std::lround(c.px.y())), int(std::lround(c.px.x())));
    if (std::isfinite(depth) && depth > 0) z.push_back(depth);
  }
  if (z.empty()) return std::nullopt;
  return std::pair{median(z), 0.5 * *std::min_element(z.begin(), z.end())};
}

std::shared_ptr<map::Frame> makeFrame(int index, const std::shared_ptr<geometry::PinholeCamera>& camera,
                                      const ConvergenceFrame& f) {
  auto frame = std::make_shared<map::Frame>(index, double(index), camera, f.image, 5);
  frame->setPose(f.T_world_cam.inverse());
  return frame;
}

double relativeError(const Seed& s, double truth) { return std::abs(1.0 / s.mu - truth) / truth; }
double relativeSigma(const Seed& s) { return std::sqrt(s.sigma2) / s.mu; }

// One prior on one reference keyframe: the mapper's filter with the convergence test of
// `filter`, and (with `curves`) the same seeds with the convergence test off (the error and
// sigma curves).
void runPrior(PriorKind prior, int ref, const ConvergenceFrame& reference, std::pair<double, double> scene_depth,
              const std::vector<std::shared_ptr<map::Frame>>& previous,
              const std::vector<std::shared_ptr<map::Frame>>& following,
              const std::shared_ptr<geometry::PinholeCamera>& camera, const DepthFilterOptions& filter,
              bool curves, Tally& tally) {
  const cv::Mat prior_depth = prior == PriorKind::Cnn ? reference.depth_prior : cv::Mat();
  const auto truthOf = [&](const Seed& s) {
    return singleTrueDepth(reference.depth_gt, *camera, s.px, s.level);
  };

  DepthFilterOptions live_options = filter;
  live_options.prior = prior;
  DepthFilter live(live_options);
  map::Map live_map;
  const auto live_kf = makeFrame(ref, camera, reference);  // promotion adds features to it
  const auto [depth_median, depth_min] = scene_depth;
  live_map.addKeyframe(live_kf);
  live.addKeyframe(live_kf, depth_median, depth_min, prior_depth);
  for (const Seed& s : live.seeds()) tally.seeds += truthOf(s).has_value();

  DepthFilterOptions curve_options = live_options;
  curve_options.convergence_threshold = std::numeric_limits<double>::infinity();
  curve_options.relative_threshold = std::numeric_limits<double>::infinity();
  DepthFilter curve(curve_options);
  map::Map curve_map;
  if (curves) {
    const auto curve_kf = makeFrame(ref, camera, reference);
    curve_map.addKeyframe(curve_kf);
    curve.addKeyframe(curve_kf, depth_median, depth_min, prior_depth);
  }
  std::map<int, int> recorded;  // seed id -> updates already recorded
  const auto record = [&]() {
    if (!curves) return;
    for (const Seed& s : curve.seeds()) {
      const auto truth = truthOf(s);
      if (!truth) continue;
      auto [it, fresh] = recorded.emplace(s.id, s.updates);
      if (!fresh && it->second == s.updates) continue;
      it->second = s.updates;
      if (s.updates >= int(tally.curve_seeds.size())) continue;
      ++tally.curve_seeds[size_t(s.updates)];
      tally.curve_error[size_t(s.updates)] += relativeError(s, *truth);
      tally.curve_sigma[size_t(s.updates)] += relativeSigma(s);
    }
  };
  record();
  std::vector<ConvergedSeed> converged;
  const auto update = [&](const map::Frame& frame, bool newest_only) {
    auto promoted = live.updateSeeds(frame, live_map, newest_only).promoted;
    converged.insert(converged.end(), std::make_move_iterator(promoted.begin()), std::make_move_iterator(promoted.end()));
    if (curves) curve.updateSeeds(frame, curve_map, newest_only);
    record();
  };
  for (const auto& keyframe : previous) update(*keyframe, /*newest_only=*/true);  // re-fed, oldest first
  for (const auto& frame : following) update(*frame, /*newest_only=*/false);

  for (const ConvergedSeed& c : converged) {
    const auto truth = truthOf(c.seed);
    if (!truth) continue;
    ++tally.converged;
    ++tally.histogram[size_t(c.seed.updates - 1)];  // 1 .. re-fed keyframes + following frames
    tally.updates.push_back(c.seed.updates);
    const double e = relativeError(c.seed, *truth);
    tally.errors.push_back(e);
    tally.truths.push_back(*truth);
    tally.sigmas.push_back(relativeSigma(c.seed));
  }
}

// The share of `errors` for which `keep` holds (0 for none).
double shareOf(const std::vector<double>& errors, const std::function<bool(double)>& keep) {
  if (errors.empty()) return 0.0;
  return double(std::count_if(errors.begin(), errors.end(), keep)) / double(errors.size());
}

std::vector<DepthBinConvergence> byDepth(const Tally& t, const ConvergenceOptions& options) {
  std::vector<DepthBinConvergence> bins;
  double lower = 0;
  for (size_t b = 0; b <= options.depth_bin_edges_m.size(); ++b) {
    const double upper = b < options.depth_bin_edges_m.size() ? options.depth_bin_edges_m[b]
                                                               : std::numeric_limits<double>::infinity();
    DepthBinConvergence bin;
    bin.min_m = lower;
    bin.max_m = upper;
    std::vector<double> errors, sigmas;
    for (size_t i = 0; i < t.truths.size(); ++i)
      if (t.truths[i] >= lower && t.truths[i] < upper) {
        errors.push_back(t.errors[i]);
        sigmas.push_back(t.sigmas[i]);
      }
    bin.converged = int(errors.size());
    if (!errors.empty()) {
      bin.wrong_fraction = shareOf(errors, [&](double e) { return e > options.wrong_error; });
      bin.median_error = median(errors);
      bin.median_sigma = median(sigmas);
    }
    bins.push_back(bin);
    lower = upper;
  }
  return bins;
}

PriorConvergence summarise(const Tally& t, const ConvergenceOptions& options) {
  PriorConvergence p;
  p.seeds = t.seeds;
  p.converged = t.converged;
  p.updates_histogram = t.histogram;
  p.median_updates = median(t.updates);
  p.wrong_fraction = shareOf(t.errors, [&](double e) { return e > options.wrong_error; });
  p.accurate_fraction = shareOf(t.errors, [&](double e) { return e <= options.accurate_error; });
  p.median_converged_error = median(t.errors);
  for (size_t k = 0; k < t.curve_seeds.size(); ++k) {
    ConvergenceCurvePoint c;
    c.updates = int(k);
    c.seeds = t.curve_seeds[k];
    if (c.seeds > 0) {
      c.mean_abs_error = t.curve_error[k] / c.seeds;
      c.mean_sigma = t.curve_sigma[k] / c.seeds;
    }
    p.curve.push_back(c);
  }
  p.by_depth = byDepth(t, options);
  return p;
}

}  // namespace

std::optional<double> singleTrueDepth(const cv::Mat& depth_gt, const geometry::PinholeCamera& camera,
                                      const geometry::Vec2& px, int level) {
  const int half = (tracking::kAlignPatchHalf + 1) << level;
  const int u = int(std::lround(px.x())), v = int(std::lround(px.y()));
  if (u < half || v < half || u >= depth_gt.cols - half || v >= depth_gt.rows - half) return std::nullopt;
  double lo = std::numeric_limits<double>::infinity(), hi = 0;
  for (int dy = -half; dy <= half; ++dy) {
    const float* row = depth_gt.ptr<float>(v + dy);
    for (int dx = -half; dx <= half; ++dx) {
      const double z = row[u + dx];
      if (!std::isfinite(z) || z <= 0) return std::nullopt;
      lo = std::min(lo, z);
      hi = std::max(hi, z);
    }
  }
  if (hi > 1.02 * lo) return std::nullopt;
  return double(depth_gt.at<float>(v, u)) / camera.unproject(px).normalized().z();
}

DepthFilterOptions commonTestOptions(const ConvergenceOptions& options) {
  DepthFilterOptions common = options.filter;
  if (common.relative == RelativeConvergence::CnnSeeds) common.relative = RelativeConvergence::All;
  return common;
}

std::vector<int> referenceKeyframes(int frame_count, const ConvergenceOptions& options) {
  std::vector<int> references;
  for (int r = std::max(options.refeed_keyframes, 0); r + options.updates < frame_count; r += options.reference_every)
    references.push_back(r);
  return references;
}

ConvergenceReport runConvergenceExperiment(const geometry::PinholeCamera& camera, int frame_count,
                                           const std::function<ConvergenceFrame(int)>& read,
                                           const ConvergenceOptions& options,
                                           const std::function<void(int, int)>& progress) {
  if (options.updates < 1) throw InputError("convergence experiment", "updates", "at least 1");
  if (options.reference_every < 1)
    throw InputError("convergence experiment", "reference_every", "at least 1");
  if (!std::is_sorted(options.depth_bin_edges_m.begin(), options.depth_bin_edges_m.end(), std::less_equal<>()) ||
      (!options.depth_bin_edges_m.empty() && !(options.depth_bin_edges_m.front() > 0)))
    throw InputError("convergence experiment", "depth_bin_edges_m", "positive, strictly increasing edges");
  if (options.refeed_keyframes < 0)
    throw InputError("convergence experiment", "refeed_keyframes", "0 or more");
  const std::vector<int> references = referenceKeyframes(frame_count, options);
  if (references.empty())
    throw InputError("convergence experiment", "frames " + std::to_string(frame_count),
                     "more than " + std::to_string(options.refeed_keyframes + options.updates) +
                         " (re-fed keyframes, a reference keyframe and its updates)");

  const auto cam = std::make_shared<geometry::PinholeCamera>(camera);
  // A seed measures every re-fed keyframe and every following frame: that many updates at most.
  const int most_updates = options.refeed_keyframes + options.updates;
  Tally cnn(most_updates), svo(most_updates), svo_own(most_updates);
  const DepthFilterOptions common = commonTestOptions(options);
  const bool svo_test_differs = common.relative != options.filter.relative;
  ConvergenceReport report;
  for (size_t n = 0; n < references.size(); ++n) {
    const int ref = references[n];
    const ConvergenceFrame reference = read(ref);
    checkFrame(reference, camera, ref, true);
    const auto scene_depth = sceneDepth(*makeFrame(ref, cam, reference), reference.depth_gt, options.filter);
    if (!scene_depth) {
      ++report.skipped_references;
      if (progress) progress(int(n) + 1, int(references.size()));
      continue;
    }
    std::vector<std::shared_ptr<map::Frame>> previous, following;
    for (int i = options.refeed_keyframes; i >= 1; --i) {
      const ConvergenceFrame f = read(ref - i);
      checkFrame(f, camera, ref - i, false);
      previous.push_back(makeFrame(ref - i, cam, f));
    }
    for (int i = 1; i <= options.updates; ++i) {
      const ConvergenceFrame f = read(ref + i);
      checkFrame(f, camera, ref + i, false);
      following.push_back(makeFrame(ref + i, cam, f));
    }
    // The CNN run as the mapper's filter (a seed without depth at its pixel keeps its SVO prior's test).
    runPrior(PriorKind::Cnn, ref, reference, *scene_depth, previous, following, cam, options.filter, true, cnn);
    runPrior(PriorKind::Svo, ref, reference, *scene_depth, previous, following, cam, common, true, svo);
    if (svo_test_differs)
      runPrior(PriorKind::Svo, ref, reference, *scene_depth, previous, following, cam, options.filter, false, svo_own);
    ++report.reference_keyframes;
    if (progress) progress(int(n) + 1, int(references.size()));
  }
  if (report.reference_keyframes == 0)
    throw InputError("convergence experiment", "reference keyframes",
                     "one with corners of known ground-truth depth (all " + std::to_string(references.size()) +
                         " had none: blank frames?)");
  report.cnn = summarise(cnn, options);
  report.svo = summarise(svo, options);
  if (svo_test_differs) {
    report.svo_own_test = summarise(svo_own, options);
    report.svo_own_test->curve = report.svo.curve;  // the same seeds, untested
  }
  return report;
}

}  // namespace cnnsvo::mapping
