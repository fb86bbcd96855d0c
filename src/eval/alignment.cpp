#include "cnnsvo/eval/alignment.hpp"

#include <cmath>

#include <Eigen/Eigenvalues>
#include <Eigen/SVD>
#include <stdexcept>

#include "cnnsvo/error.hpp"

namespace cnnsvo::eval {

using geometry::Mat3;
using geometry::Vec3;

AlignmentKind parseAlignment(const std::string& name) {
  if (name == "none") return AlignmentKind::None;
  if (name == "se3") return AlignmentKind::SE3;
  if (name == "sim3") return AlignmentKind::Sim3;
  throw InputError("--align", name, "one of se3, sim3, none");
}

std::string alignmentName(AlignmentKind kind) {
  switch (kind) {
    case AlignmentKind::None: return "none";
    case AlignmentKind::SE3: return "se3";
    case AlignmentKind::Sim3: return "sim3";
  }
  return "?";
}

geometry::SE3 Similarity::apply(const geometry::SE3& T) const {
  // R * R_est keeps the rotation matrix exactly as the product (no re-orthonormalisation),
  // as evo does when it transforms a trajectory.
  const Mat3 R_new = R * T.rotation().matrix();
  Eigen::Matrix<double, 3, 4> Rt;
  Rt.leftCols<3>() = R_new;
  Rt.col(3) = apply(T.translation());
  return geometry::SE3::fromMatrix(Rt, 1e-3);
}

Similarity umeyama(const std::vector<Vec3>& est, const std::vector<Vec3>& ref, bool with_scale) {
  if (est.size() != ref.size())
    throw std::invalid_argument("Umeyama alignment needs corresponding point sets");
  const size_t n = est.size();
  if (n < 3)
    throw std::invalid_argument("Umeyama alignment needs at least 3 corresponding points, got " +
                                std::to_string(n));
  Vec3 mean_est = Vec3::Zero(), mean_ref = Vec3::Zero();
  for (size_t i = 0; i < n; ++i) {
    mean_est += est[i];
    mean_ref += ref[i];
  }
  mean_est /= double(n);
  mean_ref /= double(n);

  double sigma_est = 0.0;  // variance of the estimate points
  Mat3 cov = Mat3::Zero(); // (1/n) sum (ref - mean_ref)(est - mean_est)^T
  Mat3 scatter_est = Mat3::Zero();
  for (size_t i = 0; i < n; ++i) {
    const Vec3 de = est[i] - mean_est;
    sigma_est += de.squaredNorm();
    cov += (ref[i] - mean_ref) * de.transpose();
    scatter_est += de * de.transpose();
  }
  sigma_est /= double(n);
  cov /= double(n);

  // Collinear (or coincident) estimate points leave the rotation about their line free.
  const Eigen::SelfAdjointEigenSolver<Mat3> spread(scatter_est);
  const Vec3 ev = spread.eigenvalues();  // ascending
  if (!(ev(2) > 0.0) || ev(1) <= 1e-12 * ev(2))
    throw std::invalid_argument(
        "Umeyama alignment is undetermined: the estimate positions are collinear or coincident");

  // A reference that never moves would take every estimate onto its one point: scale 0 and an
  // ATE of 0, a perfect score for nothing. (A collinear reference, a straight drive, leaves the
  // rotation about its line free, the SVD picking one, but the scale and the ATE are determined.)
  double sigma_ref = 0.0;
  for (size_t i = 0; i < n; ++i) sigma_ref += (ref[i] - mean_ref).squaredNorm();
  sigma_ref /= double(n);
  if (!(sigma_ref > 1e-20 * (1.0 + mean_ref.squaredNorm())))
    throw std::invalid_argument(
        "Umeyama alignment is undetermined: the reference positions are coincident (it never moves)");

  const Eigen::JacobiSVD<Mat3> svd(cov, Eigen::ComputeFullU | Eigen::ComputeFullV);
  Mat3 S = Mat3::Identity();
  if (svd.matrixU().determinant() * svd.matrixV().determinant() < 0) S(2, 2) = -1.0;

  Similarity sim;
  sim.R = svd.matrixU() * S * svd.matrixV().transpose();
  sim.scale = with_scale ? (svd.singularValues().asDiagonal() * S).trace() / sigma_est : 1.0;
  sim.t = mean_ref - sim.scale * sim.R * mean_est;
  return sim;
}

Similarity align(const std::vector<Vec3>& est, const std::vector<Vec3>& ref, AlignmentKind kind) {
  if (kind == AlignmentKind::None) return Similarity{};
  return umeyama(est, ref, kind == AlignmentKind::Sim3);
}

PositionError alignedPositionError(const std::vector<Vec3>& est, const std::vector<Vec3>& ref,
                                   bool with_scale) {
  PositionError e;
  e.alignment = umeyama(est, ref, with_scale);
  double sq = 0;
  for (size_t i = 0; i < est.size(); ++i) sq += (e.alignment.apply(est[i]) - ref[i]).squaredNorm();
  e.rmse = std::sqrt(sq / double(est.size()));
  return e;
}

}  // namespace cnnsvo::eval
