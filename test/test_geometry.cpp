// Geometry suite: SO3/SE3 Lie-group operations, the pinhole camera with radial-tangential
// distortion and the projection Jacobians. Every check is a property that fails when the
// implementation is wrong (round trips, group identities, numerical derivatives, known answers).
#include <gtest/gtest.h>

#include <cmath>
#include <limits>
#include <numbers>
#include <random>
#include <stdexcept>
#include <vector>

#include "cnnsvo/geometry/pinhole_camera.hpp"
#include "cnnsvo/geometry/se3.hpp"
#include "cnnsvo/geometry/so3.hpp"

namespace {

using cnnsvo::geometry::Distortion;
using cnnsvo::geometry::hat;
using cnnsvo::geometry::Mat3;
using cnnsvo::geometry::Mat4;
using cnnsvo::geometry::Mat6;
using cnnsvo::geometry::PinholeCamera;
using cnnsvo::geometry::SE3;
using cnnsvo::geometry::SO3;
using cnnsvo::geometry::Vec2;
using cnnsvo::geometry::Vec3;
using cnnsvo::geometry::Vec6;

constexpr double kPi = std::numbers::pi;

// Random helpers on a fixed seed so failures reproduce.
class Rng {
 public:
  explicit Rng(unsigned seed) : gen_(seed) {}
  double uniform(double lo, double hi) {
    return std::uniform_real_distribution<double>(lo, hi)(gen_);
  }
  Vec3 unitVector() {
    std::normal_distribution<double> n(0.0, 1.0);
    Vec3 v;
    do {
      v = Vec3(n(gen_), n(gen_), n(gen_));
    } while (v.norm() < 1e-3);
    return v.normalized();
  }
  Vec3 vector(double scale) {
    return Vec3(uniform(-scale, scale), uniform(-scale, scale), uniform(-scale, scale));
  }
  // Rotation vector with angle uniform in [lo, hi).
  Vec3 rotationVector(double lo, double hi) { return unitVector() * uniform(lo, hi); }
  SE3 pose(double translation_scale = 5.0) {
    return SE3(SO3::exp(rotationVector(0.0, kPi)), vector(translation_scale));
  }

 private:
  std::mt19937 gen_;
};

double maxAbs(const Eigen::MatrixXd& m) { return m.cwiseAbs().maxCoeff(); }

Mat3 rotZ(double theta) {
  Mat3 R;
  R << std::cos(theta), -std::sin(theta), 0, std::sin(theta), std::cos(theta), 0, 0, 0, 1;
  return R;
}

// ---------------------------------------------------------------------------------------------
// SO3

TEST(Hat, MatchesCrossProduct) {
  Rng rng(1);
  for (int i = 0; i < 20; ++i) {
    const Vec3 a = rng.vector(3.0), b = rng.vector(3.0);
    EXPECT_LT((hat(a) * b - a.cross(b)).norm(), 1e-12);
    EXPECT_LT(maxAbs(hat(a) + hat(a).transpose()), 1e-15);  // skew-symmetric
  }
}

TEST(SO3, ExpIsARotationAndMatchesAngleAxis) {
  Rng rng(2);
  for (int i = 0; i < 200; ++i) {
    const Vec3 w = rng.rotationVector(0.0, kPi);
    const Mat3 R = SO3::exp(w).matrix();
    EXPECT_LT(maxAbs(R * R.transpose() - Mat3::Identity()), 1e-12);
    EXPECT_NEAR(R.determinant(), 1.0, 1e-12);
    const Mat3 expected = Eigen::AngleAxisd(w.norm(), w.normalized()).toRotationMatrix();
    EXPECT_LT(maxAbs(R - expected), 1e-12) << "w = " << w.transpose();
  }
}

TEST(SO3, LogOfExpRoundTripsRandomVectors) {
  Rng rng(3);
  for (int i = 0; i < 1000; ++i) {
    const Vec3 w = rng.rotationVector(0.0, kPi - 1e-6);
    const Vec3 back = SO3::exp(w).log();
    EXPECT_LT((back - w).norm(), 1e-9 * std::max(1.0, w.norm())) << "w = " << w.transpose();
  }
}

TEST(SO3, LogOfExpRoundTripsTinyAngles) {
  Rng rng(4);
  for (double angle : {1e-15, 1e-12, 1e-10, 1e-9, 1e-8, 3e-8, 1e-7, 1e-6, 1e-5, 1e-3}) {
    for (int i = 0; i < 20; ++i) {
      const Vec3 w = rng.unitVector() * angle;
      const Vec3 back = SO3::exp(w).log();
      // Relative to the angle itself: a wrong small-angle branch shows up here.
      EXPECT_LT((back - w).norm(), 1e-9 * angle) << "angle " << angle << " w " << w.transpose();
      EXPECT_NEAR(SO3::exp(w).angle(), angle, 1e-9 * angle);
    }
  }
  EXPECT_LT(SO3().log().norm(), 1e-300);
  EXPECT_LT(maxAbs(SO3::exp(Vec3::Zero()).matrix() - Mat3::Identity()), 1e-15);
}

TEST(SO3, LogOfExpRoundTripsNearPi) {
  Rng rng(5);
  for (double gap : {1e-6 + 1e-9, 1e-5, 1e-4, 1e-3, 1e-2}) {
    for (int i = 0; i < 50; ++i) {
      const Vec3 w = rng.unitVector() * (kPi - gap);
      const Vec3 back = SO3::exp(w).log();
      EXPECT_LT((back - w).norm(), 1e-8) << "pi - " << gap << ", w " << w.transpose();
    }
  }
}

TEST(SO3, ExpOfLogRoundTripsIncludingAngleExactlyPi) {
  Rng rng(6);
  std::vector<Mat3> rotations;
  for (int i = 0; i < 300; ++i)
    rotations.push_back(SO3::exp(rng.rotationVector(0.0, kPi)).matrix());
  for (int i = 0; i < 20; ++i)
    rotations.push_back(Eigen::AngleAxisd(kPi, rng.unitVector()).toRotationMatrix());
  rotations.push_back(Mat3::Identity());
  rotations.push_back(Eigen::Vector3d(1, -1, -1).asDiagonal());  // pi about x
  for (const Mat3& R : rotations) {
    const SO3 r = SO3::fromMatrix(R);
    const Vec3 w = r.log();
    EXPECT_LE(w.norm(), kPi + 1e-12);
    EXPECT_LT(maxAbs(SO3::exp(w).matrix() - R), 1e-9) << R;
  }
}

TEST(SO3, QuaternionConstructorNormalisesAndQuaternionHasNonNegativeW) {
  const Eigen::Quaterniond q(2.0, 0.0, 0.0, 2.0);  // 90 deg about z, norm 2*sqrt(2)
  const SO3 r(q);
  EXPECT_LT((r * Vec3::UnitX() - Vec3::UnitY()).norm(), 1e-12);
  const Eigen::Quaterniond back = SO3(Eigen::Quaterniond(-0.5, -0.5, -0.5, -0.5)).quaternion();
  EXPECT_GE(back.w(), 0.0);
  EXPECT_NEAR(back.norm(), 1.0, 1e-12);
  EXPECT_NEAR(back.w(), 0.5, 1e-12);
}

TEST(SO3, CompositionInverseAndAdjoint) {
  Rng rng(7);
  for (int i = 0; i < 100; ++i) {
    const SO3 a = SO3::exp(rng.rotationVector(0.0, kPi));
    const SO3 b = SO3::exp(rng.rotationVector(0.0, kPi));
    const Vec3 p = rng.vector(10.0);
    EXPECT_LT(maxAbs((a * a.inverse()).matrix() - Mat3::Identity()), 1e-12);
    EXPECT_LT(((a * b) * p - a * (b * p)).norm(), 1e-11);
    EXPECT_LT(maxAbs((a * b).inverse().matrix() - (b.inverse() * a.inverse()).matrix()), 1e-12);
    EXPECT_LT(((a * b).matrix() - a.matrix() * b.matrix()).norm(), 1e-12);
    // R exp(w) R^T == exp(Ad_R w).
    const Vec3 w = rng.rotationVector(0.0, 3.0);
    const Mat3 lhs = (a * SO3::exp(w) * a.inverse()).matrix();
    const Mat3 rhs = SO3::exp(a.adjoint() * w).matrix();
    EXPECT_LT(maxAbs(lhs - rhs), 1e-11);
  }
}

TEST(SO3, FromMatrixRejectsNonRotations) {
  EXPECT_THROW(SO3::fromMatrix(1.01 * Mat3::Identity()), std::invalid_argument);
  EXPECT_THROW(SO3::fromMatrix(0.5 * rotZ(0.3)), std::invalid_argument);
  EXPECT_THROW(SO3::fromMatrix(Eigen::Vector3d(1, 1, -1).asDiagonal()), std::invalid_argument);
  EXPECT_THROW(SO3::fromMatrix(-rotZ(0.7)), std::invalid_argument);  // det -1
  Mat3 nan_matrix = Mat3::Identity();
  nan_matrix(1, 2) = std::numeric_limits<double>::quiet_NaN();
  EXPECT_THROW(SO3::fromMatrix(nan_matrix), std::invalid_argument);
  Mat3 inf_matrix = Mat3::Identity();
  inf_matrix(0, 0) = std::numeric_limits<double>::infinity();
  EXPECT_THROW(SO3::fromMatrix(inf_matrix), std::invalid_argument);
  Mat3 sheared = Mat3::Identity();
  sheared(0, 1) = 0.01;
  EXPECT_THROW(SO3::fromMatrix(sheared), std::invalid_argument);

  // A valid rotation is accepted and kept exactly as given (trajectory files' precision).
  Mat3 rounded = rotZ(0.3);
  rounded(0, 0) += 2e-7;  // within the default tolerance of 1e-4
  const SO3 r = SO3::fromMatrix(rounded);
  EXPECT_EQ(r.matrix(), rounded);
  // The tolerance argument is honoured.
  EXPECT_THROW(SO3::fromMatrix(rounded, 1e-9), std::invalid_argument);
}

// ---------------------------------------------------------------------------------------------
// SE3

TEST(SE3, LogOfExpRoundTripsRandomTangents) {
  Rng rng(11);
  for (int i = 0; i < 1000; ++i) {
    Vec6 xi;
    xi << rng.vector(10.0), rng.rotationVector(0.0, kPi - 1e-3);
    const Vec6 back = SE3::exp(xi).log();
    EXPECT_LT((back - xi).norm(), 1e-9 * std::max(1.0, xi.norm())) << "xi " << xi.transpose();
  }
}

TEST(SE3, LogOfExpRoundTripsTinyAndNearPiRotations) {
  Rng rng(12);
  std::vector<double> angles = {0.0, 1e-12, 1e-9, 1e-8, 1e-7, 9.9e-7, 1e-6, 1.01e-6, 1e-5, 1e-3};
  for (double gap : {1e-6 + 1e-9, 1e-5, 1e-3}) angles.push_back(kPi - gap);
  for (double angle : angles) {
    for (int i = 0; i < 20; ++i) {
      Vec6 xi;
      xi << rng.vector(3.0), rng.unitVector() * angle;
      const Vec6 back = SE3::exp(xi).log();
      // Near pi the rotation part determines the translation part through V^-1, whose
      // conditioning grows as 1/(pi - angle); allow for that.
      const double tol = angle > 3.0 ? 1e-6 : 1e-9;
      EXPECT_LT((back.head<3>() - xi.head<3>()).norm(), tol * xi.head<3>().norm())
          << "angle " << angle << " xi " << xi.transpose();
      EXPECT_LE((back.tail<3>() - xi.tail<3>()).norm(), angle > 3.0 ? 1e-8 : 1e-9 * angle)
          << "angle " << angle << " xi " << xi.transpose();
    }
  }
}

TEST(SE3, ExpOfLogRoundTripsRandomPoses) {
  Rng rng(13);
  for (int i = 0; i < 500; ++i) {
    const SE3 T = rng.pose(20.0);
    const SE3 back = SE3::exp(T.log());
    EXPECT_LT(maxAbs(back.matrix() - T.matrix()), 1e-9) << T.matrix();
  }
  // Rotation by exactly pi.
  const SE3 half_turn(SO3::fromMatrix(Eigen::Vector3d(-1, -1, 1).asDiagonal()), Vec3(1, 2, 3));
  EXPECT_LT(maxAbs(SE3::exp(half_turn.log()).matrix() - half_turn.matrix()), 1e-9);
  // Identity.
  EXPECT_LT(SE3().log().norm(), 1e-300);
}

TEST(SE3, ExpKnownAnswers) {
  // Pure translation: exp([t; 0]) translates by t.
  Vec6 xi;
  xi << 1.5, -2.0, 0.25, 0, 0, 0;
  const SE3 t = SE3::exp(xi);
  EXPECT_LT(maxAbs(t.rotation().matrix() - Mat3::Identity()), 1e-15);
  EXPECT_LT((t.translation() - Vec3(1.5, -2.0, 0.25)).norm(), 1e-15);
  EXPECT_LT((t * Vec3(1, 1, 1) - Vec3(2.5, -1.0, 1.25)).norm(), 1e-14);

  // Pure rotation by 90 deg about z: x -> y, y -> -x, z fixed.
  xi << 0, 0, 0, 0, 0, kPi / 2;
  const SE3 r = SE3::exp(xi);
  EXPECT_LT((r * Vec3::UnitX() - Vec3::UnitY()).norm(), 1e-15);
  EXPECT_LT((r * Vec3::UnitY() + Vec3::UnitX()).norm(), 1e-15);
  EXPECT_LT((r * Vec3::UnitZ() - Vec3::UnitZ()).norm(), 1e-15);
  EXPECT_LT(r.translation().norm(), 1e-15);

  // Screw motion: unit velocity along x while turning by theta about z traces an arc of a
  // circle; the end point is (sin(theta)/theta, (1 - cos(theta))/theta, 0).
  const double theta = kPi / 2;
  xi << 1, 0, 0, 0, 0, theta;
  const SE3 arc = SE3::exp(xi);
  EXPECT_LT(
      (arc.translation() - Vec3(std::sin(theta) / theta, (1 - std::cos(theta)) / theta, 0)).norm(),
      1e-14);
  // Translation along the rotation axis is unaffected by the rotation.
  xi << 0, 0, 2, 0, 0, theta;
  EXPECT_LT((SE3::exp(xi).translation() - Vec3(0, 0, 2)).norm(), 1e-14);
}

TEST(SE3, CompositionAndInverse) {
  Rng rng(14);
  for (int i = 0; i < 200; ++i) {
    const SE3 A = rng.pose(), B = rng.pose();
    const Vec3 p = rng.vector(10.0);
    EXPECT_LT(maxAbs((A * A.inverse()).matrix() - Mat4::Identity()), 1e-12);
    EXPECT_LT(maxAbs((A.inverse() * A).matrix() - Mat4::Identity()), 1e-12);
    EXPECT_LT(((A * B) * p - A * (B * p)).norm(), 1e-11);
    EXPECT_LT((A.inverse() * (A * p) - p).norm(), 1e-11);
    EXPECT_LT(maxAbs((A * B).inverse().matrix() - (B.inverse() * A.inverse()).matrix()), 1e-11);
    // matrix() agrees with the group operations.
    EXPECT_LT(maxAbs((A * B).matrix() - A.matrix() * B.matrix()), 1e-11);
    EXPECT_LT(maxAbs(A.inverse().matrix() - A.matrix().inverse()), 1e-11);
    const Eigen::Vector4d ph = A.matrix() * p.homogeneous();
    EXPECT_LT((ph.head<3>() - A * p).norm(), 1e-11);
    EXPECT_DOUBLE_EQ(ph(3), 1.0);
    EXPECT_EQ(A.matrix().row(3), Eigen::RowVector4d(0, 0, 0, 1));
    EXPECT_EQ(A.matrix3x4(), A.matrix().topRows<3>());
    // fromMatrix is the inverse of matrix(), for both overloads.
    EXPECT_LT(maxAbs(SE3::fromMatrix(A.matrix()).matrix() - A.matrix()), 1e-15);
    EXPECT_LT(maxAbs(SE3::fromMatrix(A.matrix3x4()).matrix() - A.matrix()), 1e-15);
  }
}

TEST(SE3, FromMatrixRejectsBadInput) {
  Eigen::Matrix<double, 3, 4> Rt = Eigen::Matrix<double, 3, 4>::Zero();
  Rt.leftCols<3>() = 2.0 * Mat3::Identity();
  EXPECT_THROW(SE3::fromMatrix(Rt), std::invalid_argument);
  Rt.leftCols<3>() = Mat3::Identity();
  Rt(1, 3) = std::numeric_limits<double>::quiet_NaN();  // NaN translation
  EXPECT_THROW(SE3::fromMatrix(Rt), std::invalid_argument);
  Mat4 T = Mat4::Identity();
  T(2, 2) = -1;  // reflection
  EXPECT_THROW(SE3::fromMatrix(T), std::invalid_argument);
}

TEST(SE3, AdjointConjugatesExp) {
  Rng rng(15);
  for (int i = 0; i < 200; ++i) {
    const SE3 T = rng.pose();
    Vec6 xi;
    xi << rng.vector(2.0), rng.rotationVector(0.0, 2.5);
    const Mat4 lhs = (T * SE3::exp(xi) * T.inverse()).matrix();
    const Mat4 rhs = SE3::exp(T.adjoint() * xi).matrix();
    EXPECT_LT(maxAbs(lhs - rhs), 1e-10) << "T\n" << T.matrix() << "\nxi " << xi.transpose();
  }
  // Ad of a product is the product of the Ads; Ad of the inverse is the inverse.
  const SE3 A = rng.pose(), B = rng.pose();
  EXPECT_LT(maxAbs((A * B).adjoint() - A.adjoint() * B.adjoint()), 1e-11);
  EXPECT_LT(maxAbs(A.inverse().adjoint() - A.adjoint().inverse()), 1e-10);
}

TEST(SE3, InterpolateEndpointsAndMidpoints) {
  Rng rng(16);
  for (int i = 0; i < 50; ++i) {
    const SE3 a = rng.pose(), b = rng.pose();
    EXPECT_LT(maxAbs(cnnsvo::geometry::interpolate(a, b, 0.0).matrix() - a.matrix()), 1e-12);
    EXPECT_LT(maxAbs(cnnsvo::geometry::interpolate(a, b, 1.0).matrix() - b.matrix()), 1e-9);
    // Geodesic: the half-way pose h satisfies a^-1 h == h^-1 b.
    const SE3 h = cnnsvo::geometry::interpolate(a, b, 0.5);
    EXPECT_LT(maxAbs((a.inverse() * h).matrix() - (h.inverse() * b).matrix()), 1e-9);
  }

  // Pure translation: the midpoint.
  const SE3 ta(SO3(), Vec3(1, 2, 3)), tb(SO3(), Vec3(5, -2, 4));
  const SE3 tm = cnnsvo::geometry::interpolate(ta, tb, 0.5);
  EXPECT_LT((tm.translation() - Vec3(3, 0, 3.5)).norm(), 1e-12);
  EXPECT_LT(maxAbs(tm.rotation().matrix() - Mat3::Identity()), 1e-12);
  const SE3 tq = cnnsvo::geometry::interpolate(ta, tb, 0.25);
  EXPECT_LT((tq.translation() - Vec3(2, 1, 3.25)).norm(), 1e-12);

  // Pure rotation about z by theta: half of theta, about z, no translation.
  const double theta = 2.0;
  const SE3 ra, rb(SO3::fromMatrix(rotZ(theta)), Vec3::Zero());
  const SE3 rm = cnnsvo::geometry::interpolate(ra, rb, 0.5);
  EXPECT_LT(maxAbs(rm.rotation().matrix() - rotZ(theta / 2)), 1e-12);
  EXPECT_LT(rm.translation().norm(), 1e-12);
  EXPECT_LT((rm.rotation().log() - Vec3(0, 0, theta / 2)).norm(), 1e-12);

  // The same relative rotation from a non-identity start: a * Rz(theta/2).
  const SE3 a = rng.pose();
  const SE3 b = a * SE3(SO3::fromMatrix(rotZ(theta)), Vec3::Zero());
  const SE3 m = cnnsvo::geometry::interpolate(a, b, 0.5);
  EXPECT_LT(maxAbs(m.matrix() - (a * SE3(SO3::fromMatrix(rotZ(theta / 2)), Vec3::Zero())).matrix()),
            1e-11);
}

// ---------------------------------------------------------------------------------------------
// PinholeCamera

PinholeCamera distortedCamera() {
  // EuRoC-like 752x480 with strong barrel distortion.
  Distortion d;
  d.k1 = -0.28;
  d.k2 = 0.07;
  d.p1 = 2e-4;
  d.p2 = -1e-4;
  d.k3 = 0.01;
  return PinholeCamera(752, 480, 458.0, 457.0, 367.2, 248.4, d);
}

PinholeCamera undistortedCamera() { return PinholeCamera(752, 480, 458.0, 457.0, 367.2, 248.4); }

// Grid over the whole image, borders and corners included.
std::vector<Vec2> pixelGrid(const PinholeCamera& cam, double step) {
  std::vector<Vec2> px;
  std::vector<double> xs, ys;
  for (double x = 0; x < cam.width(); x += step) xs.push_back(x);
  xs.push_back(cam.width() - 1.0);
  for (double y = 0; y < cam.height(); y += step) ys.push_back(y);
  ys.push_back(cam.height() - 1.0);
  for (double y : ys)
    for (double x : xs) px.emplace_back(x + 0.25, y + 0.5);  // off the integer lattice too
  for (double y : ys)
    for (double x : xs) px.emplace_back(x, y);
  return px;
}

void expectUnprojectRoundTrip(const PinholeCamera& cam) {
  double worst = 0;
  for (const Vec2& px : pixelGrid(cam, 8.0)) {
    const Vec3 f = cam.unproject(px);
    EXPECT_NEAR(f.norm(), 1.0, 1e-12);
    EXPECT_GT(f.z(), 0.0);
    const Vec2 back = cam.project(f);
    worst = std::max(worst, (back - px).norm());
    EXPECT_LT((back - px).norm(), 1e-6) << "pixel " << px.transpose() << " -> " << back.transpose();
    // The same through the unit plane, and scale invariance of project.
    EXPECT_LT((cam.projectUnitPlane(cam.unprojectToUnitPlane(px)) - px).norm(), 1e-6);
    EXPECT_LT((cam.project(7.5 * f) - back).norm(), 1e-9);
  }
  ::testing::Test::RecordProperty("worst_roundtrip_px", std::to_string(worst));
}

TEST(PinholeCamera, ProjectUnprojectRoundTripStrongDistortion) {
  expectUnprojectRoundTrip(distortedCamera());
}

TEST(PinholeCamera, ProjectUnprojectRoundTripNoDistortion) {
  const PinholeCamera cam = undistortedCamera();
  expectUnprojectRoundTrip(cam);
  // Known answer without distortion: the principal point looks straight ahead, and
  // (cx + fx, cy) looks along (1, 0, 1).
  EXPECT_LT((cam.unproject(Vec2(367.2, 248.4)) - Vec3::UnitZ()).norm(), 1e-15);
  EXPECT_LT((cam.unproject(Vec2(367.2 + 458.0, 248.4)) - Vec3(1, 0, 1).normalized()).norm(), 1e-12);
  EXPECT_LT((cam.project(Vec3(2, -1, 4)) - Vec2(367.2 + 458.0 * 0.5, 248.4 - 457.0 * 0.25)).norm(),
            1e-12);
}

TEST(PinholeCamera, DistortionMovesPixelsAsTheModelSays) {
  // Known answer: a point on the unit plane at (0.5, 0) distorts radially by
  // 1 + k1 r^2 + k2 r^4 + k3 r^6 plus the tangential terms p2 (r^2 + 2x^2) in x, p1 r^2 in y.
  const PinholeCamera cam = distortedCamera();
  const double x = 0.5, r2 = 0.25;
  const double radial = 1 - 0.28 * r2 + 0.07 * r2 * r2 + 0.01 * r2 * r2 * r2;
  const double xd = x * radial + (-1e-4) * (r2 + 2 * x * x);
  const double yd = 2e-4 * r2;
  EXPECT_LT(
      (cam.projectUnitPlane(Vec2(x, 0)) - Vec2(458.0 * xd + 367.2, 457.0 * yd + 248.4)).norm(),
      1e-12);
}

TEST(PinholeCamera, UnprojectInvertsProjectForRandomPoints) {
  const PinholeCamera cam = distortedCamera();
  Rng rng(21);
  for (int i = 0; i < 500; ++i) {
    const Vec3 p(rng.uniform(-0.7, 0.7), rng.uniform(-0.45, 0.45), 1.0);
    const Vec3 p_scaled = p * rng.uniform(0.5, 50.0);
    const Vec3 f = cam.unproject(cam.project(p_scaled));
    EXPECT_LT((f - p.normalized()).norm(), 1e-10) << p.transpose();
  }
}

// Central differences with step h.
template <int Rows, int Cols, typename F>
Eigen::Matrix<double, Rows, Cols> numericJacobian(F f, const Eigen::Matrix<double, Cols, 1>& x,
                                                  double h = 1e-6) {
  Eigen::Matrix<double, Rows, Cols> J;
  for (int c = 0; c < Cols; ++c) {
    Eigen::Matrix<double, Cols, 1> xp = x, xm = x;
    xp(c) += h;
    xm(c) -= h;
    J.col(c) = (f(xp) - f(xm)) / (2 * h);
  }
  return J;
}

template <typename A, typename B>
void expectJacobianNear(const A& analytic, const B& numeric, double rel, const std::string& what) {
  const double scale = std::max(1.0, analytic.cwiseAbs().maxCoeff());
  EXPECT_LT((analytic - numeric).cwiseAbs().maxCoeff(), rel * scale) << what << "\nanalytic\n"
                                                                     << analytic << "\nnumeric\n"
                                                                     << numeric;
}

TEST(PinholeCamera, ProjectJacobianMatchesNumericalDifferentiation) {
  Rng rng(22);
  for (const PinholeCamera& cam : {distortedCamera(), undistortedCamera()}) {
    for (int i = 0; i < 200; ++i) {
      const double z = rng.uniform(0.5, 30.0);
      const Vec3 p(rng.uniform(-0.75, 0.75) * z, rng.uniform(-0.5, 0.5) * z, z);
      const auto f = [&](const Vec3& q) -> Vec2 { return cam.project(q); };
      expectJacobianNear(cam.projectJacobian(p), numericJacobian<2, 3>(f, p), 1e-5,
                         "projectJacobian at " + std::to_string(p.x()) + "," +
                             std::to_string(p.y()) + "," + std::to_string(p.z()));
    }
  }
}

TEST(PinholeCamera, DistortionJacobianMatchesNumericalDifferentiation) {
  Rng rng(23);
  const PinholeCamera cam = distortedCamera();
  // projectUnitPlane = focal * distort(xy) + c, so distort = (pixel - c) / focal.
  const auto distorted = [&](const Vec2& xy) -> Vec2 {
    const Vec2 px = cam.projectUnitPlane(xy);
    return Vec2((px.x() - cam.cx()) / cam.fx(), (px.y() - cam.cy()) / cam.fy());
  };
  for (int i = 0; i < 300; ++i) {
    const Vec2 xy(rng.uniform(-0.9, 0.9), rng.uniform(-0.6, 0.6));
    expectJacobianNear(cam.distortionJacobian(xy), numericJacobian<2, 2>(distorted, xy), 1e-5,
                       "distortionJacobian");
  }
  // Each coefficient on its own, so that one wrong term cannot hide behind the others.
  for (int k = 0; k < 5; ++k) {
    Distortion d;
    double* coeff[5] = {&d.k1, &d.k2, &d.p1, &d.p2, &d.k3};
    *coeff[k] = k == 2 || k == 3 ? 0.05 : 0.3;  // tangential 0.3 folds the image: no camera
    const PinholeCamera single(752, 480, 458.0, 457.0, 367.2, 248.4, d);
    const auto dist1 = [&](const Vec2& xy) -> Vec2 {
      const Vec2 px = single.projectUnitPlane(xy);
      return Vec2((px.x() - single.cx()) / single.fx(), (px.y() - single.cy()) / single.fy());
    };
    for (int i = 0; i < 20; ++i) {
      const Vec2 xy(rng.uniform(-0.9, 0.9), rng.uniform(-0.6, 0.6));
      expectJacobianNear(single.distortionJacobian(xy), numericJacobian<2, 2>(dist1, xy), 1e-5,
                         "distortionJacobian, coefficient " + std::to_string(k));
    }
  }
  // Zero distortion: the identity.
  EXPECT_LT(
      maxAbs(undistortedCamera().distortionJacobian(Vec2(0.3, -0.2)) - Eigen::Matrix2d::Identity()),
      1e-15);
}

TEST(UnitPlaneJacobianWrtPose, MatchesNumericalDifferentiation) {
  Rng rng(24);
  for (int i = 0; i < 200; ++i) {
    const double z = rng.uniform(0.5, 30.0);
    const Vec3 p(rng.uniform(-1.0, 1.0) * z, rng.uniform(-0.6, 0.6) * z, z);
    const auto f = [&](const Vec6& xi) -> Vec2 {
      const Vec3 q = SE3::exp(xi) * p;
      return Vec2(q.x() / q.z(), q.y() / q.z());
    };
    expectJacobianNear(cnnsvo::geometry::unitPlaneJacobianWrtPose(p),
                       numericJacobian<2, 6>(f, Vec6::Zero().eval()), 1e-5,
                       "unitPlaneJacobianWrtPose");
  }
}

TEST(UnitPlaneJacobianWrtPose, IsMinusRpgSvoJacobianXyz2uv) {
  Rng rng(25);
  for (int i = 0; i < 100; ++i) {
    const double z = rng.uniform(0.5, 30.0);
    const Vec3 p(rng.uniform(-1.0, 1.0) * z, rng.uniform(-0.6, 0.6) * z, z);
    const double x = p.x(), y = p.y();
    const double z_inv = 1.0 / z, z_inv2 = z_inv * z_inv;
    // rpg_svo Frame::jacobian_xyz2uv, written out as the known answer.
    Eigen::Matrix<double, 2, 6> svo;
    svo << -z_inv, 0.0, x * z_inv2, x * y * z_inv2, -(1.0 + x * x * z_inv2), y * z_inv,  //
        0.0, -z_inv, y * z_inv2, 1.0 + y * y * z_inv2, -x * y * z_inv2, -x * z_inv;
    EXPECT_LT(maxAbs(cnnsvo::geometry::unitPlaneJacobianWrtPose(p) + svo), 1e-12)
        << "p " << p.transpose();
  }
}

TEST(PinholeCamera, IsInFrameWithBorderAndLevel) {
  const PinholeCamera cam(640, 480, 500.0, 500.0, 320.0, 240.0);
  // Level 0, no border: [0, 640) x [0, 480).
  EXPECT_TRUE(cam.isInFrame(Vec2(0, 0)));
  EXPECT_TRUE(cam.isInFrame(Vec2(639, 479)));
  EXPECT_TRUE(cam.isInFrame(Vec2(639.9, 479.9)));
  EXPECT_FALSE(cam.isInFrame(Vec2(640, 10)));
  EXPECT_FALSE(cam.isInFrame(Vec2(10, 480)));
  EXPECT_FALSE(cam.isInFrame(Vec2(-0.1, 10)));
  EXPECT_FALSE(cam.isInFrame(Vec2(10, -0.1)));
  // Level 1: [0, 320) x [0, 240).
  EXPECT_TRUE(cam.isInFrame(Vec2(319, 100), 0, 1));
  EXPECT_FALSE(cam.isInFrame(Vec2(320, 100), 0, 1));
  EXPECT_TRUE(cam.isInFrame(Vec2(100, 239), 0, 1));
  EXPECT_FALSE(cam.isInFrame(Vec2(100, 240), 0, 1));
  // Level 1, border 8: [8, 312) x [8, 232).
  EXPECT_FALSE(cam.isInFrame(Vec2(7, 100), 8, 1));
  EXPECT_TRUE(cam.isInFrame(Vec2(8, 100), 8, 1));
  EXPECT_TRUE(cam.isInFrame(Vec2(311.9, 100), 8, 1));
  EXPECT_FALSE(cam.isInFrame(Vec2(312, 100), 8, 1));
  EXPECT_FALSE(cam.isInFrame(Vec2(312.5, 100), 8, 1));
  EXPECT_FALSE(cam.isInFrame(Vec2(100, 7.9), 8, 1));
  EXPECT_TRUE(cam.isInFrame(Vec2(100, 231), 8, 1));
  EXPECT_FALSE(cam.isInFrame(Vec2(100, 232), 8, 1));
  // Level 0, border 8: [8, 632).
  EXPECT_TRUE(cam.isInFrame(Vec2(631, 100), 8, 0));
  EXPECT_FALSE(cam.isInFrame(Vec2(632, 100), 8, 0));
  // Level 2: [0, 160) x [0, 120).
  EXPECT_TRUE(cam.isInFrame(Vec2(159, 119), 0, 2));
  EXPECT_FALSE(cam.isInFrame(Vec2(160, 50), 0, 2));
  EXPECT_FALSE(cam.isInFrame(Vec2(50, 120), 0, 2));
}

TEST(PinholeCamera, ConstructorRejectsBadParameters) {
  const double nan = std::numeric_limits<double>::quiet_NaN();
  const double inf = std::numeric_limits<double>::infinity();
  EXPECT_THROW(PinholeCamera(0, 480, 500, 500, 320, 240), std::invalid_argument);
  EXPECT_THROW(PinholeCamera(-640, 480, 500, 500, 320, 240), std::invalid_argument);
  EXPECT_THROW(PinholeCamera(640, 0, 500, 500, 320, 240), std::invalid_argument);
  EXPECT_THROW(PinholeCamera(640, 480, 0, 500, 320, 240), std::invalid_argument);
  EXPECT_THROW(PinholeCamera(640, 480, -500, 500, 320, 240), std::invalid_argument);
  EXPECT_THROW(PinholeCamera(640, 480, 500, 0, 320, 240), std::invalid_argument);
  EXPECT_THROW(PinholeCamera(640, 480, nan, 500, 320, 240), std::invalid_argument);
  EXPECT_THROW(PinholeCamera(640, 480, inf, 500, 320, 240), std::invalid_argument);
  EXPECT_THROW(PinholeCamera(640, 480, 500, 500, nan, 240), std::invalid_argument);
  EXPECT_THROW(PinholeCamera(640, 480, 500, 500, 320, inf), std::invalid_argument);
  EXPECT_THROW(PinholeCamera(640, 480, 500, 500, 5000, 240), std::invalid_argument);  // outside
  EXPECT_THROW(PinholeCamera(640, 480, 500, 500, 320, -1), std::invalid_argument);
  Distortion bad;
  bad.k2 = nan;
  EXPECT_THROW(PinholeCamera(640, 480, 500, 500, 320, 240, bad), std::invalid_argument);
  // The message names the parameter.
  try {
    PinholeCamera(640, 480, -1, 500, 320, 240);
    ADD_FAILURE() << "fx = -1 accepted";
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("fx"), std::string::npos) << e.what();
  }
  EXPECT_NO_THROW(PinholeCamera(640, 480, 500, 500, 320, 240));
  EXPECT_THROW(PinholeCamera(640, 480, 1e300, 500, 320, 240), std::invalid_argument);
  EXPECT_THROW(PinholeCamera(640, 480, 500, 480001, 320, 240), std::invalid_argument);
  EXPECT_NO_THROW(PinholeCamera(640, 480, 640000, 480000, 320, 240));  // 0.06 degrees: the limit
  // Barrel distortion so strong that the image folds back (the distorted radius peaks at 0.27
  // on the unit plane, the corners lie at 0.8): no ray for the border pixels.
  Distortion fold;
  fold.k1 = -2.0;
  try {
    PinholeCamera(640, 480, 500, 500, 320, 240, fold);
    ADD_FAILURE() << "a folding distortion accepted";
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("cam_d0..cam_d4"), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find("can be undone"), std::string::npos) << e.what();
  }
  // A fold just inside the corners (k1 = -0.3: the distorted radius peaks at 0.70, the corners
  // lie at 0.8): Newton ends at a finite point that maps 400+ px away from the corner pixel,
  // which only the round-trip tolerance notices.
  Distortion corner_fold;
  corner_fold.k1 = -0.3;
  EXPECT_THROW(PinholeCamera(640, 480, 500, 500, 320, 240, corner_fold), std::invalid_argument);
  EXPECT_NO_THROW(distortedCamera());  // a real lens's strong barrel: invertible
  // Far past the fold (k1 = -1e4 to -1e6): each border pixel maps back to itself, from a ray on
  // the branch beyond the fold, mirrored through the centre. Accepted, a KITTI run ended 0.67 m
  // off (0.011 m with the right camera); the fold on the way out is what refuses it now. At
  // k1 = -1e14 and -1e16 the fold's band is narrower than the samples' spacing: the mirrored
  // ray itself (distorted away from itself) refuses those.
  for (const double k1 : {-1e4, -1e5, -1e6, -1e14, -1e16}) {
    Distortion far;
    far.k1 = k1;
    EXPECT_THROW(PinholeCamera(640, 480, 500, 500, 320, 240, far), std::invalid_argument) << "k1 " << k1;
  }
}

}  // namespace
