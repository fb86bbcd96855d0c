#pragma once
// Pinhole camera with radial-tangential distortion (OpenCV / rpg_vikit model, k1 k2 p1 p2 k3).
// Conventions follow rpg_vikit: unproject() returns the unit bearing vector, isInFrame()
// checks [border, size/2^level - border) on a pyramid level.
#include <array>
#include <string>

#include "cnnsvo/geometry/so3.hpp"

namespace cnnsvo::geometry {

struct Distortion {
  double k1 = 0, k2 = 0, p1 = 0, p2 = 0, k3 = 0;
  bool isZero() const { return k1 == 0 && k2 == 0 && p1 == 0 && p2 == 0 && k3 == 0; }
};

class PinholeCamera {
 public:
  // Throws std::invalid_argument naming the bad parameter (sizes > 0, focal lengths > 0,
  // everything finite).
  PinholeCamera(int width, int height, double fx, double fy, double cx, double cy,
                Distortion distortion = {});

  int width() const { return width_; }
  int height() const { return height_; }
  double fx() const { return fx_; }
  double fy() const { return fy_; }
  double cx() const { return cx_; }
  double cy() const { return cy_; }
  const Distortion& distortion() const { return distortion_; }

  // Camera point (z > 0) to pixel.
  Vec2 project(const Vec3& p_cam) const;
  // Undistorted unit-plane point (x/z, y/z) to pixel.
  Vec2 projectUnitPlane(const Vec2& xy) const;
  // Pixel to undistorted unit-plane point; Newton iterations invert the distortion to 1e-12.
  Vec2 unprojectToUnitPlane(const Vec2& px) const;
  // Pixel to unit-length bearing vector.
  Vec3 unproject(const Vec2& px) const;

  // d(pixel)/d(p_cam), 2x3, including the distortion.
  Eigen::Matrix<double, 2, 3> projectJacobian(const Vec3& p_cam) const;
  // d(distorted unit-plane point)/d(undistorted unit-plane point), 2x2.
  Eigen::Matrix2d distortionJacobian(const Vec2& xy) const;

  // Pixel (at pyramid `level`, i.e. full-resolution pixel / 2^level) inside
  // [border, size/2^level - border) on both axes.
  bool isInFrame(const Vec2& px, int border = 0, int level = 0) const;

  // Converts unit-plane errors to pixels (rpg_vikit errorMultiplier2).
  double errorMultiplier() const { return fx_ < 0 ? -fx_ : fx_; }

  std::string describe() const;  // one line, for logs

 private:
  Vec2 distort(const Vec2& xy) const;
  // Whether distort() has a positive Jacobian all the way from the centre out to `xy`.
  bool unfoldedOutTo(const Vec2& xy) const;
  void requireInvertibleDistortion() const;  // std::invalid_argument naming cam_d0..cam_d4

  int width_, height_;
  double fx_, fy_, cx_, cy_;
  Distortion distortion_;
};

// Derivative of the unit-plane projection of exp(xi) * p with respect to the left pose
// perturbation xi = [translation; rotation] at xi = 0, 2x6. rpg_svo's
// Frame::jacobian_xyz2uv is the negative of this.
Eigen::Matrix<double, 2, 6> unitPlaneJacobianWrtPose(const Vec3& p_cam);

}  // namespace cnnsvo::geometry
