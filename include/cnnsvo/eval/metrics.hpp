#pragma once
// Trajectory error metrics as the field computes them: absolute trajectory error (evo APE,
// translation part), relative pose error (evo RPE) and the KITTI devkit's segment errors.
#include <limits>
#include <optional>
#include <string>
#include <vector>

#include "cnnsvo/eval/alignment.hpp"
#include "cnnsvo/eval/association.hpp"
#include "cnnsvo/io/trajectory_io.hpp"

namespace cnnsvo::eval {

// Statistics of no values are NaN (JSON null), never a perfect 0.
struct ErrorStats {
  static constexpr double kNone = std::numeric_limits<double>::quiet_NaN();
  size_t count = 0;
  double rmse = kNone, mean = kNone, median = kNone, max = kNone, min = kNone;
};
// median as numpy: the mean of the two middle values for an even count. Empty input -> count 0
// and NaN statistics.
ErrorStats computeStats(std::vector<double> values);

enum class DeltaUnit { Frames, Metres };
DeltaUnit parseDeltaUnit(const std::string& name);  // "frames", "m"

struct RpeResult {
  double delta = 1;
  DeltaUnit unit = DeltaUnit::Frames;
  ErrorStats translation;   // metres
  ErrorStats rotation_deg;  // degrees
};

// The associated, aligned pair of trajectories every metric works on.
struct AlignedPair {
  Association association;
  Similarity alignment;
  std::vector<geometry::SE3> est;  // aligned estimate poses, association order
  std::vector<geometry::SE3> ref;  // matching reference poses
};

AlignedPair associateAndAlign(const io::Trajectory& est, const io::Trajectory& ref,
                              double max_diff, AlignmentKind kind);

// Per-pair position error ||p_ref - p_est|| (metres).
std::vector<double> absoluteErrors(const AlignedPair& pair);

// RPE is evo's: E = (Q_i^-1 Q_j)^-1 (P_i^-1 P_j) with R^T inverses, angle via quaternion.
// Pairs (i, j) of associated poses: frames = every delta-th pose, consecutive; metres = evo's
// accumulated path of the aligned estimate (a pose is taken each time the path since the
// last one reaches delta).
std::vector<std::pair<size_t, size_t>> rpePairs(const std::vector<geometry::SE3>& est,
                                                double delta, DeltaUnit unit);
RpeResult relativeErrors(const AlignedPair& pair, double delta, DeltaUnit unit);

// Rotation angle of a relative pose in radians, acos(clamp((trace(R) - 1) / 2)) as the devkit.
double rotationAngle(const geometry::Mat3& R);

// Rotation angle in radians via the nearest unit quaternion, as evo (scipy) computes it.
double rotationAngleFromQuaternion(const geometry::Mat3& R);

// Relative pose error matrix for frames i -> j: (Q_i^-1 Q_j)^-1 (P_i^-1 P_j), in 4x4 matrices
// with R^T as the inverse of a rotation (evo's se3_inverse).
geometry::Mat4 relativePoseError(const geometry::SE3& ref_i, const geometry::SE3& ref_j,
                                 const geometry::SE3& est_i, const geometry::SE3& est_j);

}  // namespace cnnsvo::eval
