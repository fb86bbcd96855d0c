#include "cnnsvo/geometry/pinhole_camera.hpp"

#include <cmath>
#include <sstream>
#include <stdexcept>

namespace cnnsvo::geometry {

namespace {
void require(bool ok, const std::string& field, const std::string& expected) {
  if (!ok) throw std::invalid_argument(field + ": expected " + expected);
}
}  // namespace

PinholeCamera::PinholeCamera(int width, int height, double fx, double fy, double cx, double cy,
                             Distortion d)
    : width_(width), height_(height), fx_(fx), fy_(fy), cx_(cx), cy_(cy), distortion_(d) {
  require(width > 0, "cam_width", "a positive integer");
  require(height > 0, "cam_height", "a positive integer");
  // At least 1 px: below it the central pixel spans more than 45 degrees (cam_fx: 1e-300 passed).
  // At most 1000 image sides: a field of view under 0.06 degrees is no lens's (a long telephoto
  // has 50), and cam_fx: 1e300 ran to a failed evaluation.
  require(std::isfinite(fx) && fx >= 1 && fx <= 1000.0 * width, "cam_fx",
          "a finite focal length of 1 px to 1000 image widths");
  require(std::isfinite(fy) && fy >= 1 && fy <= 1000.0 * height, "cam_fy",
          "a finite focal length of 1 px to 1000 image heights");
  require(std::isfinite(cx) && cx >= 0 && cx <= width,
          "cam_cx", "a principal point inside the image (0 to " + std::to_string(width) + " px)");
  require(std::isfinite(cy) && cy >= 0 && cy <= height,
          "cam_cy", "a principal point inside the image (0 to " + std::to_string(height) + " px)");
  require(std::isfinite(d.k1) && std::isfinite(d.k2) && std::isfinite(d.p1) &&
              std::isfinite(d.p2) && std::isfinite(d.k3),
          "cam_d0..cam_d4", "finite distortion coefficients");
  requireInvertibleDistortion();
}

// Coefficients that fold the image back on itself (the distorted radius stops growing inside
// the frame) have no inverse there: undistortion would return some other ray, silently. Every
// pixel of the border (the farthest from the centre) must map back to itself, from a ray the
// distortion reaches without folding: its Jacobian stays positive on the way out from the
// centre. (With k1 = -1e4 the border pixels map back from rays on the far branch, mirrored
// through the centre: the round trip alone passed them.)
bool PinholeCamera::unfoldedOutTo(const Vec2& xy) const {
  // A ray on the far branch is mirrored through the centre (distorted away from itself); the
  // samples below can step over a fold's narrow band there (at k1 = -1e14 and beyond).
  if (!(distort(xy).dot(xy) > 0)) return false;
  for (int k = 1; k <= 64; ++k)
    if (!(distortionJacobian(xy * (k / 64.0)).determinant() > 0)) return false;
  return true;
}

void PinholeCamera::requireInvertibleDistortion() const {
  if (distortion_.isZero()) return;
  const double w = width_ - 1.0, h = height_ - 1.0;
  for (int i = 0; i <= 16; ++i) {
    const double t = i / 16.0;
    for (const Vec2& px : {Vec2(t * w, 0), Vec2(t * w, h), Vec2(0, t * h), Vec2(w, t * h)}) {
      const Vec2 xy = unprojectToUnitPlane(px);
      const Vec2 back = projectUnitPlane(xy);
      if (!back.allFinite() || (back - px).norm() > 1e-3 || !unfoldedOutTo(xy)) {
        std::ostringstream where;
        where << "distortion coefficients that can be undone over the image (pixel " << px.x() << ", " << px.y()
              << " has no undistorted ray)";
        require(false, "cam_d0..cam_d4", where.str());
      }
    }
  }
}

Vec2 PinholeCamera::distort(const Vec2& xy) const {
  if (distortion_.isZero()) return xy;
  const auto& d = distortion_;
  const double x = xy.x(), y = xy.y();
  const double r2 = x * x + y * y;
  const double radial = 1.0 + r2 * (d.k1 + r2 * (d.k2 + r2 * d.k3));
  return {x * radial + 2.0 * d.p1 * x * y + d.p2 * (r2 + 2.0 * x * x),
          y * radial + d.p1 * (r2 + 2.0 * y * y) + 2.0 * d.p2 * x * y};
}

Eigen::Matrix2d PinholeCamera::distortionJacobian(const Vec2& xy) const {
  const auto& d = distortion_;
  const double x = xy.x(), y = xy.y();
  const double r2 = x * x + y * y;
  const double radial = 1.0 + r2 * (d.k1 + r2 * (d.k2 + r2 * d.k3));
  // d(radial)/d(r2), and d(r2)/dx = 2x, d(r2)/dy = 2y.
  const double dradial = d.k1 + r2 * (2.0 * d.k2 + 3.0 * r2 * d.k3);
  Eigen::Matrix2d J;
  J(0, 0) = radial + x * dradial * 2.0 * x + 2.0 * d.p1 * y + 6.0 * d.p2 * x;
  J(0, 1) = x * dradial * 2.0 * y + 2.0 * d.p1 * x + 2.0 * d.p2 * y;
  J(1, 0) = y * dradial * 2.0 * x + 2.0 * d.p1 * x + 2.0 * d.p2 * y;
  J(1, 1) = radial + y * dradial * 2.0 * y + 6.0 * d.p1 * y + 2.0 * d.p2 * x;
  return J;
}

Vec2 PinholeCamera::projectUnitPlane(const Vec2& xy) const {
  const Vec2 xd = distort(xy);
  return {fx_ * xd.x() + cx_, fy_ * xd.y() + cy_};
}

Vec2 PinholeCamera::project(const Vec3& p) const {
  return projectUnitPlane(Vec2(p.x() / p.z(), p.y() / p.z()));
}

Vec2 PinholeCamera::unprojectToUnitPlane(const Vec2& px) const {
  const Vec2 xd((px.x() - cx_) / fx_, (px.y() - cy_) / fy_);
  if (distortion_.isZero()) return xd;
  // Newton on distort(xy) = xd, started at the distorted point; converges in a few steps
  // for the moderate distortion of real lenses.
  Vec2 xy = xd;
  for (int iter = 0; iter < 50; ++iter) {
    const Vec2 residual = distort(xy) - xd;
    const Vec2 step = distortionJacobian(xy).lu().solve(residual);
    xy -= step;
    if (step.norm() < 1e-14) break;
  }
  return xy;
}

Vec3 PinholeCamera::unproject(const Vec2& px) const {
  const Vec2 xy = unprojectToUnitPlane(px);
  return Vec3(xy.x(), xy.y(), 1.0).normalized();
}

Eigen::Matrix<double, 2, 3> PinholeCamera::projectJacobian(const Vec3& p) const {
  const double z_inv = 1.0 / p.z();
  const Vec2 xy(p.x() * z_inv, p.y() * z_inv);
  Eigen::Matrix<double, 2, 3> d_xy_d_p;
  d_xy_d_p << z_inv, 0, -xy.x() * z_inv,  //
      0, z_inv, -xy.y() * z_inv;
  const Eigen::Matrix2d focal = Eigen::Vector2d(fx_, fy_).asDiagonal();
  return focal * distortionJacobian(xy) * d_xy_d_p;
}

bool PinholeCamera::isInFrame(const Vec2& px, int border, int level) const {
  const int w = width_ >> level, h = height_ >> level;
  return px.x() >= border && px.x() < w - border && px.y() >= border && px.y() < h - border;
}

std::string PinholeCamera::describe() const {
  std::ostringstream s;
  s << "pinhole " << width_ << "x" << height_ << " fx " << fx_ << " fy " << fy_ << " cx " << cx_
    << " cy " << cy_;
  if (!distortion_.isZero())
    s << " k1 " << distortion_.k1 << " k2 " << distortion_.k2 << " p1 " << distortion_.p1
      << " p2 " << distortion_.p2 << " k3 " << distortion_.k3;
  return s.str();
}

Eigen::Matrix<double, 2, 6> unitPlaneJacobianWrtPose(const Vec3& p) {
  const double z_inv = 1.0 / p.z();
  Eigen::Matrix<double, 2, 3> d_xy_d_p;
  d_xy_d_p << z_inv, 0, -p.x() * z_inv * z_inv,  //
      0, z_inv, -p.y() * z_inv * z_inv;
  // exp(xi) p ~ p + upsilon + omega x p  =>  d p / d xi = [I, -hat(p)].
  Eigen::Matrix<double, 3, 6> d_p_d_xi;
  d_p_d_xi << Mat3::Identity(), -hat(p);
  return d_xy_d_p * d_p_d_xi;
}

}  // namespace cnnsvo::geometry
