#pragma once
// The bundle adjustment's residual: the unit-plane reprojection error of a world point in a
// keyframe, in pixels (times the focal length), with the pose T_cam_world as [angle-axis w,
// translation t] and the point as [x, y, z]. Two forms of the same function: the templated
// functor (for automatic differentiation: the oracle in tests), and the cost Ceres solves with,
// whose Jacobians are analytic (a quarter of the BA's time went to automatic differentiation):
//   p = R(w) X + t,  r = f (p_xy / p_z - obs),
//   dr/dp = f / p_z [1 0 -p_x/p_z; 0 1 -p_y/p_z],
//   dr/dt = dr/dp,  dr/dX = dr/dp R,  dr/dw = dr/dp (-[R X]x) J_l(w),
// with J_l the left Jacobian of SO(3): exp(w + e) = exp(J_l(w) e) exp(w) to first order.
#include <ceres/ceres.h>
#include <ceres/rotation.h>

#include <limits>

#include "cnnsvo/geometry/so3.hpp"

namespace cnnsvo::mapping {

struct ReprojectionError {
  ReprojectionError(const geometry::Vec2& unit_plane, double focal) : obs(unit_plane), f(focal) {}
  template <typename T>
  bool operator()(const T* pose, const T* point, T* residual) const {
    T p[3];
    ceres::AngleAxisRotatePoint(pose, point, p);
    p[0] += pose[3];
    p[1] += pose[4];
    p[2] += pose[5];
    if (!(p[2] > T(0))) return false;  // behind the camera: see ReprojectionCost
    residual[0] = T(f) * (p[0] / p[2] - T(obs.x()));
    residual[1] = T(f) * (p[1] / p[2] - T(obs.y()));
    return true;
  }
  geometry::Vec2 obs;
  double f;
};

// What every residual of one pose needs of its rotation: R(w) and J_l(w), each costing a sine
// and a cosine. The bundle adjustment computes them once per pose and evaluation point (a
// ceres::EvaluationCallback) instead of once per residual. `w` says which rotation they are of.
struct PoseTerms {
  static constexpr double kUnset = std::numeric_limits<double>::quiet_NaN();
  geometry::Vec3 w = geometry::Vec3::Constant(kUnset);  // NaN: for no pose
  geometry::Mat3 R = geometry::Mat3::Constant(kUnset), J_l = geometry::Mat3::Constant(kUnset);
  void computeFor(const double* pose);
  bool areFor(const double* pose) const { return w.x() == pose[0] && w.y() == pose[1] && w.z() == pose[2]; }
};

// A point at or behind the camera has no reprojection (its mirror image through the centre
// reprojects to the same pixel): the cost then fails, so Ceres rejects the step that put it there.
class ReprojectionCost final : public ceres::SizedCostFunction<2, 6, 3> {
 public:
  // `shared`: the pose's terms kept up to date by the caller, or null. Terms that are not for
  // the pose being evaluated are not used (the cost computes its own), so a stale cache slows
  // the cost down and never makes it wrong.
  ReprojectionCost(const geometry::Vec2& unit_plane, double focal, const PoseTerms* shared = nullptr)
      : obs_(unit_plane), f_(focal), shared_(shared) {}
  bool Evaluate(double const* const* parameters, double* residuals, double** jacobians) const override;

 private:
  geometry::Vec2 obs_;
  double f_;
  const PoseTerms* shared_;
};

// J_l(w) of SO(3) (exact; a series near w = 0).
geometry::Mat3 leftJacobianSO3(const geometry::Vec3& w);

}  // namespace cnnsvo::mapping
