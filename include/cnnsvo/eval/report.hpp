#pragma once
// One evaluation of an estimate against a reference, printed as a table or as JSON
// (keys ate_rmse, ate_mean, ate_median, ate_max, scale, rpe, segments).
#include <iosfwd>
#include <optional>
#include <string>

#include <nlohmann/json.hpp>

#include "cnnsvo/eval/kitti_segments.hpp"
#include "cnnsvo/eval/metrics.hpp"

namespace cnnsvo::eval {

struct EvaluationOptions {
  double max_diff = 0.01;  // seconds, timestamp association
  AlignmentKind alignment = AlignmentKind::SE3;
  bool kitti_segments = false;
  std::optional<double> rpe_delta;  // RPE only when set
  DeltaUnit rpe_unit = DeltaUnit::Frames;
};

struct Evaluation {
  std::string estimate_source, reference_source;
  size_t estimate_poses = 0, reference_poses = 0;
  EvaluationOptions options;
  AlignedPair pair;
  ErrorStats ate;
  std::optional<RpeResult> rpe;
  std::optional<KittiSegmentResult> segments;
};

Evaluation evaluate(const io::Trajectory& est, const io::Trajectory& ref,
                    const EvaluationOptions& options);

void printTable(std::ostream& out, const Evaluation& e);
nlohmann::json toJson(const Evaluation& e);

}  // namespace cnnsvo::eval
