#pragma once
// Trajectory alignment by Umeyama's method (1991): the similarity (or rigid) transform that
// best maps estimate positions onto reference positions in the least-squares sense.
#include <string>
#include <vector>

#include "cnnsvo/geometry/se3.hpp"

namespace cnnsvo::eval {

enum class AlignmentKind { None, SE3, Sim3 };
AlignmentKind parseAlignment(const std::string& name);  // "none", "se3", "sim3"
std::string alignmentName(AlignmentKind kind);

// p_ref ~ scale * R * p_est + t
struct Similarity {
  geometry::Mat3 R = geometry::Mat3::Identity();
  geometry::Vec3 t = geometry::Vec3::Zero();
  double scale = 1.0;

  geometry::Vec3 apply(const geometry::Vec3& p) const { return scale * (R * p) + t; }
  // A pose's position is mapped like a point and its orientation rotated by R.
  geometry::SE3 apply(const geometry::SE3& T) const;
};

// Umeyama on corresponding points. Throws std::invalid_argument with fewer than 3 points or
// when the estimate points are (nearly) collinear, where the rotation is not determined.
Similarity umeyama(const std::vector<geometry::Vec3>& est, const std::vector<geometry::Vec3>& ref,
                   bool with_scale);

Similarity align(const std::vector<geometry::Vec3>& est, const std::vector<geometry::Vec3>& ref,
                 AlignmentKind kind);

// Corresponding positions after Umeyama alignment (with scale: Sim3): the alignment and the
// RMSE of the aligned positions (the ATE of positions already paired). Throws like umeyama.
struct PositionError {
  Similarity alignment;
  double rmse = 0;
};
PositionError alignedPositionError(const std::vector<geometry::Vec3>& est,
                                   const std::vector<geometry::Vec3>& ref, bool with_scale);

}  // namespace cnnsvo::eval
