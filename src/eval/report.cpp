#include "cnnsvo/eval/report.hpp"

#include <iomanip>
#include <ostream>
#include <sstream>

namespace cnnsvo::eval {

Evaluation evaluate(const io::Trajectory& est, const io::Trajectory& ref,
                    const EvaluationOptions& options) {
  Evaluation e;
  e.estimate_source = est.source;
  e.reference_source = ref.source;
  e.estimate_poses = est.size();
  e.reference_poses = ref.size();
  e.options = options;
  e.pair = associateAndAlign(est, ref, options.max_diff, options.alignment);
  e.ate = computeStats(absoluteErrors(e.pair));
  if (options.rpe_delta) e.rpe = relativeErrors(e.pair, *options.rpe_delta, options.rpe_unit);
  if (options.kitti_segments) e.segments = kittiSegmentErrors(e.pair, ref);
  return e;
}

namespace {
std::string unitName(DeltaUnit u) { return u == DeltaUnit::Frames ? "frames" : "m"; }

nlohmann::json statsJson(const ErrorStats& s) {
  return {{"count", s.count}, {"rmse", s.rmse}, {"mean", s.mean}, {"median", s.median},
          {"max", s.max},     {"min", s.min}};
}
}  // namespace

void printTable(std::ostream& out, const Evaluation& e) {
  const auto flags = out.flags();
  out << std::fixed;
  out << "estimate   " << e.estimate_source << " (" << e.estimate_poses << " poses)\n"
      << "reference  " << e.reference_source << " (" << e.reference_poses << " poses)\n"
      << "associated " << e.pair.association.size() << " pairs by " << e.pair.association.method
      << "\nalignment  " << alignmentName(e.options.alignment) << ", scale "
      << std::setprecision(6) << e.pair.alignment.scale << "\n\n";
  out << std::setprecision(4);
  out << "metric               rmse       mean     median        max\n";
  out << "ATE [m]        " << std::setw(10) << e.ate.rmse << ' ' << std::setw(10) << e.ate.mean
      << ' ' << std::setw(10) << e.ate.median << ' ' << std::setw(10) << e.ate.max << '\n';
  if (e.rpe) {
    const auto& r = *e.rpe;
    std::ostringstream delta;
    delta << " (delta " << std::defaultfloat << r.delta << ' ' << unitName(r.unit) << ")";
    const std::string tag = delta.str();
    if (r.translation.count == 0) {
      out << "RPE            no pose pairs" << tag << " in the estimate\n";
    } else {
      out << "RPE t [m]      " << std::setw(10) << r.translation.rmse << ' ' << std::setw(10)
          << r.translation.mean << ' ' << std::setw(10) << r.translation.median << ' '
          << std::setw(10) << r.translation.max << tag << ", " << r.translation.count << " pairs\n";
      out << "RPE R [deg]    " << std::setw(10) << r.rotation_deg.rmse << ' ' << std::setw(10)
          << r.rotation_deg.mean << ' ' << std::setw(10) << r.rotation_deg.median << ' '
          << std::setw(10) << r.rotation_deg.max << tag << '\n';
    }
  }
  if (e.segments) {
    const auto& s = *e.segments;
    if (s.count == 0)
      out << "\nKITTI segments  none: no 100 m of the reference with an estimated pose at both ends\n";
    else
      out << "\nKITTI segments  length [m]  count  t_err [%]  r_err [deg/100m]\n";
    for (const auto& l : s.per_length)
      out << "                " << std::setw(10) << std::setprecision(0) << l.length << ' '
          << std::setw(6) << l.count << ' ' << std::setw(10) << std::setprecision(4)
          << l.translation_percent << ' ' << std::setw(17) << l.rotation_deg_per_100m << '\n';
    if (s.count > 0)
      out << "                       all " << std::setw(6) << s.count << ' ' << std::setw(10)
          << s.translation_percent << ' ' << std::setw(17) << s.rotation_deg_per_100m << '\n';
    if (s.count < s.possible)
      out << "                (" << s.count << " of the reference's " << s.possible
          << " segments: the others do not start and end at estimated poses)\n";
  }
  out.flags(flags);
}

nlohmann::json toJson(const Evaluation& e) {
  nlohmann::json j;
  j["estimate"] = e.estimate_source;
  j["reference"] = e.reference_source;
  j["pairs"] = e.pair.association.size();
  j["association"] = e.pair.association.method;
  j["align"] = alignmentName(e.options.alignment);
  j["ate_rmse"] = e.ate.rmse;
  j["ate_mean"] = e.ate.mean;
  j["ate_median"] = e.ate.median;
  j["ate_max"] = e.ate.max;
  j["scale"] = e.pair.alignment.scale;
  j["rpe"] = nullptr;
  if (e.rpe)
    j["rpe"] = {{"delta", e.rpe->delta},
                {"unit", unitName(e.rpe->unit)},
                {"translation_m", statsJson(e.rpe->translation)},
                {"rotation_deg", statsJson(e.rpe->rotation_deg)}};
  j["segments"] = nullptr;
  if (e.segments) {
    nlohmann::json lengths = nlohmann::json::array();
    for (const auto& l : e.segments->per_length)
      lengths.push_back({{"length_m", l.length},
                         {"count", l.count},
                         {"translation_percent", l.translation_percent},
                         {"rotation_deg_per_100m", l.rotation_deg_per_100m}});
    j["segments"] = {{"count", e.segments->count},
                     {"possible", e.segments->possible},
                     {"translation_percent", e.segments->translation_percent},
                     {"rotation_deg_per_100m", e.segments->rotation_deg_per_100m},
                     {"per_length", lengths}};
  }
  return j;
}

}  // namespace cnnsvo::eval
