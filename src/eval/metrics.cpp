#include "cnnsvo/eval/metrics.hpp"

#include <algorithm>
#include <cmath>
#include <numeric>
#include <stdexcept>

#include "cnnsvo/error.hpp"

namespace cnnsvo::eval {

using geometry::Mat3;
using geometry::Mat4;
using geometry::SE3;
using geometry::Vec3;

ErrorStats computeStats(std::vector<double> v) {
  ErrorStats s;
  s.count = v.size();
  if (v.empty()) return s;
  double sum = 0, sum_sq = 0;
  for (double x : v) {
    sum += x;
    sum_sq += x * x;
  }
  s.mean = sum / double(v.size());
  s.rmse = std::sqrt(sum_sq / double(v.size()));
  std::sort(v.begin(), v.end());
  const size_t mid = v.size() / 2;
  s.median = v.size() % 2 ? v[mid] : 0.5 * (v[mid - 1] + v[mid]);
  s.min = v.front();
  s.max = v.back();
  return s;
}

DeltaUnit parseDeltaUnit(const std::string& name) {
  if (name == "frames" || name == "f") return DeltaUnit::Frames;
  if (name == "m" || name == "metres" || name == "meters") return DeltaUnit::Metres;
  throw InputError("--rpe-unit", name, "frames or m");
}

AlignedPair associateAndAlign(const io::Trajectory& est, const io::Trajectory& ref,
                              double max_diff, AlignmentKind kind) {
  AlignedPair pair;
  pair.association = associate(est, ref, max_diff);
  std::vector<Vec3> p_est, p_ref;
  for (size_t k = 0; k < pair.association.size(); ++k) {
    p_est.push_back(est.poses[pair.association.est[k]].translation());
    p_ref.push_back(ref.poses[pair.association.ref[k]].translation());
  }
  try {
    pair.alignment = align(p_est, p_ref, kind);
  } catch (const std::invalid_argument& e) {
    throw InputError(est.source, "alignment (" + alignmentName(kind) + ")",
                     std::string("a trajectory that determines it: ") + e.what());
  }
  for (size_t k = 0; k < pair.association.size(); ++k) {
    pair.est.push_back(pair.alignment.apply(est.poses[pair.association.est[k]]));
    pair.ref.push_back(ref.poses[pair.association.ref[k]]);
  }
  return pair;
}

std::vector<double> absoluteErrors(const AlignedPair& pair) {
  std::vector<double> e(pair.est.size());
  for (size_t k = 0; k < e.size(); ++k)
    e[k] = (pair.ref[k].translation() - pair.est[k].translation()).norm();
  return e;
}

double rotationAngle(const Mat3& R) {
  const double c = 0.5 * (R.trace() - 1.0);
  return std::acos(std::clamp(c, -1.0, 1.0));
}

double rotationAngleFromQuaternion(const Mat3& R) {
  // Nearest unit quaternion (Shepperd's method, as scipy's Rotation.from_matrix), then
  // 2 atan2(|v|, |w|): well conditioned for small angles.
  Eigen::Quaterniond q(R);
  q.normalize();
  return 2.0 * std::atan2(q.vec().norm(), std::abs(q.w()));
}

Mat4 relativePoseError(const SE3& ref_i, const SE3& ref_j, const SE3& est_i, const SE3& est_j) {
  // SE3::inverse uses R^T, as evo's se3_inverse.
  return ((ref_i.inverse() * ref_j).inverse() * (est_i.inverse() * est_j)).matrix();
}

std::vector<std::pair<size_t, size_t>> rpePairs(const std::vector<SE3>& est, double delta,
                                                DeltaUnit unit) {
  std::vector<size_t> ids;
  if (unit == DeltaUnit::Frames) {
    const auto step = static_cast<size_t>(delta);
    if (step < 1 || double(step) != delta)
      throw InputError("--rpe-delta", std::to_string(delta), "a positive whole number of frames");
    for (size_t i = 0; i < est.size(); i += step) ids.push_back(i);
  } else {
    if (!(delta > 0)) throw InputError("--rpe-delta", std::to_string(delta), "a positive distance");
    double path = 0;
    for (size_t i = 0; i < est.size(); ++i) {
      if (i > 0) path += (est[i].translation() - est[i - 1].translation()).norm();
      if (path >= delta) {
        ids.push_back(i);
        path = 0;
      }
    }
  }
  std::vector<std::pair<size_t, size_t>> pairs;
  for (size_t k = 0; k + 1 < ids.size(); ++k) pairs.emplace_back(ids[k], ids[k + 1]);
  return pairs;
}

RpeResult relativeErrors(const AlignedPair& pair, double delta, DeltaUnit unit) {
  RpeResult r;
  r.delta = delta;
  r.unit = unit;
  std::vector<double> trans, rot;
  for (const auto& [i, j] : rpePairs(pair.est, delta, unit)) {
    const Mat4 E = relativePoseError(pair.ref[i], pair.ref[j], pair.est[i], pair.est[j]);
    trans.push_back(E.topRightCorner<3, 1>().norm());
    rot.push_back(rotationAngleFromQuaternion(E.topLeftCorner<3, 3>()) * 180.0 / M_PI);
  }
  r.translation = computeStats(trans);
  r.rotation_deg = computeStats(rot);
  return r;
}

}  // namespace cnnsvo::eval
