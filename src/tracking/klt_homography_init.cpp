#include "cnnsvo/tracking/klt_homography_init.hpp"

#include <algorithm>
#include <opencv2/calib3d.hpp>
#include <opencv2/video/tracking.hpp>

#include "cnnsvo/tracking/detector_options.hpp"
#include "cnnsvo/statistics.hpp"

namespace cnnsvo::tracking {

using geometry::Mat3;
using geometry::SE3;
using geometry::Vec2;
using geometry::Vec3;

namespace {
constexpr int kMinFirstFrameFeatures = 100;  // SVO: at least 100 features, else retry

// Depths along both bearings of the point seen as f_ref and f_cur (least squares of
// d_ref * R f_ref + t = d_cur * f_cur); nullopt for near-parallel rays.
std::optional<std::pair<double, double>> triangulate(const SE3& T_cur_ref, const Vec3& f_ref,
                                                     const Vec3& f_cur) {
  Eigen::Matrix<double, 3, 2> A;
  A.col(0) = T_cur_ref.rotation() * f_ref;
  A.col(1) = -f_cur;
  const Eigen::Matrix2d AtA = A.transpose() * A;
  if (std::abs(AtA.determinant()) < 1e-12) return std::nullopt;
  const Eigen::Vector2d d = AtA.ldlt().solve(A.transpose() * (-T_cur_ref.translation()));
  return std::pair{d(0), d(1)};
}

// Reference-camera points of the tracks that triangulate in front of both cameras with a
// reprojection error within `threshold_px` in both images.
struct Triangulation {
  std::vector<int> tracks;
  std::vector<Vec3> points_ref;
};

Triangulation triangulateTracks(const SE3& T_cur_ref, const geometry::PinholeCamera& cam,
                                const std::vector<Vec2>& px_ref, const std::vector<Vec2>& px_cur,
                                double threshold_px) {
  Triangulation t;
  for (int i = 0; i < int(px_ref.size()); ++i) {
    const Vec3 f_ref = cam.unproject(px_ref[size_t(i)]);
    const Vec3 f_cur = cam.unproject(px_cur[size_t(i)]);
    const auto d = triangulate(T_cur_ref, f_ref, f_cur);
    if (!d || d->first <= 0 || d->second <= 0) continue;
    const Vec3 X_ref = f_ref * d->first;
    const Vec3 X_cur = T_cur_ref * X_ref;
    if (X_ref.z() <= 0 || X_cur.z() <= 0) continue;
    if ((cam.project(X_ref) - px_ref[size_t(i)]).norm() > threshold_px) continue;
    if ((cam.project(X_cur) - px_cur[size_t(i)]).norm() > threshold_px) continue;
    t.tracks.push_back(i);
    t.points_ref.push_back(X_ref);
  }
  return t;
}
}  // namespace

KltHomographyInit::KltHomographyInit(config::VoParameters parameters, int max_features)
    : p_(std::move(parameters)), max_features_(max_features) {}

bool KltHomographyInit::addFirstFrame(const std::shared_ptr<map::Frame>& frame) {
  px_ref_.clear();
  px_cur_.clear();
  first_.reset();
  image::FeatureGrid grid(frame->camera().width(), frame->camera().height(), p_.grid_size);
  for (const image::Corner& c : image::detectFeatures(frame->pyramid(), detectorOptions(p_, max_features_), grid))
    px_ref_.push_back(c.px);
  if (int(px_ref_.size()) < kMinFirstFrameFeatures) {
    px_ref_.clear();
    return false;
  }
  px_cur_ = px_ref_;
  first_ = frame;
  return true;
}

KltInitResult KltHomographyInit::addSecondFrame(const map::Frame& frame) {
  KltInitResult r;
  const geometry::PinholeCamera& cam = frame.camera();
  // KLT from the first frame, starting where each track was last seen (SVO's flags and sizes).
  std::vector<cv::Point2f> ref, cur;
  for (size_t i = 0; i < px_ref_.size(); ++i) {
    ref.emplace_back(float(px_ref_[i].x()), float(px_ref_[i].y()));
    cur.emplace_back(float(px_cur_[i].x()), float(px_cur_[i].y()));
  }
  std::vector<unsigned char> status;
  std::vector<float> error;
  cv::calcOpticalFlowPyrLK(first_->image(0), frame.image(0), ref, cur, status, error, cv::Size(30, 30), 4,
                           cv::TermCriteria(cv::TermCriteria::COUNT + cv::TermCriteria::EPS, 30, 0.001),
                           cv::OPTFLOW_USE_INITIAL_FLOW);
  std::vector<Vec2> kept_ref, kept_cur;
  std::vector<double> disparity;
  for (size_t i = 0; i < status.size(); ++i) {
    if (!status[i]) continue;
    const Vec2 c(cur[i].x, cur[i].y);
    if (!cam.isInFrame(c, 0)) continue;
    kept_ref.push_back(px_ref_[i]);
    kept_cur.push_back(c);
    disparity.push_back((c - px_ref_[i]).norm());
  }
  px_ref_ = kept_ref;
  px_cur_ = kept_cur;
  r.tracked = int(px_ref_.size());
  r.median_disparity = median(disparity);
  if (r.tracked < p_.init_min_tracked) {
    r.why = "KLT kept " + std::to_string(r.tracked) + " tracks, need " + std::to_string(p_.init_min_tracked);
    return r;
  }
  if (r.median_disparity < p_.init_min_disparity) {
    r.kind = KltInitResult::Kind::NoKeyframe;
    r.why = "median KLT displacement " + std::to_string(int(r.median_disparity)) + " px, need " +
            std::to_string(int(p_.init_min_disparity));
    return r;
  }

  // Homography on the unit plane, RANSAC threshold 2 px (SVO hard-codes 2 / fx).
  std::vector<cv::Point2f> uv_ref, uv_cur;
  for (size_t i = 0; i < px_ref_.size(); ++i) {
    const Vec2 a = cam.unprojectToUnitPlane(px_ref_[i]), b = cam.unprojectToUnitPlane(px_cur_[i]);
    uv_ref.emplace_back(float(a.x()), float(a.y()));
    uv_cur.emplace_back(float(b.x()), float(b.y()));
  }
  const cv::Mat H = cv::findHomography(uv_ref, uv_cur, cv::RANSAC, 2.0 / cam.fx());
  if (H.empty()) {
    r.why = "no homography between the two views";
    return r;
  }
  std::vector<cv::Mat> rotations, translations, normals;
  cv::decomposeHomographyMat(H, cv::Mat::eye(3, 3, CV_64F), rotations, translations, normals);
  // A street is not a plane: the essential matrix's motion competes with the homography's
  // (ORB-SLAM's choice between the two models, by the triangulated tracks each explains).
  cv::Mat mask;
  const cv::Mat E = cv::findEssentialMat(uv_ref, uv_cur, cv::Mat::eye(3, 3, CV_64F), cv::RANSAC, 0.999,
                                         2.0 / cam.fx(), mask);
  if (E.rows == 3 && E.cols == 3) {
    cv::Mat R_e, t_e;
    cv::recoverPose(E, uv_ref, uv_cur, cv::Mat::eye(3, 3, CV_64F), R_e, t_e, mask);
    rotations.push_back(R_e);
    translations.push_back(t_e);
  }
  const double threshold_px = p_.poseoptim_thresh;
  Triangulation best;
  SE3 best_T;
  for (size_t k = 0; k < rotations.size(); ++k) {
    Mat3 R;
    Vec3 t;
    for (int a = 0; a < 3; ++a) {
      t(a) = translations[k].at<double>(a);
      for (int b = 0; b < 3; ++b) R(a, b) = rotations[k].at<double>(a, b);
    }
    if (t.norm() < 1e-9) continue;
    const SE3 T(geometry::SO3::fromMatrix(R, 1e-3).normalized(), t.normalized());
    Triangulation tri = triangulateTracks(T, cam, px_ref_, px_cur_, threshold_px);
    if (tri.tracks.size() > best.tracks.size()) {
      best = std::move(tri);
      best_T = T;
    }
  }
  r.inliers = int(best.tracks.size());
  if (r.inliers < p_.init_min_inliers) {
    r.why = "homography: " + std::to_string(r.inliers) + " triangulated inliers, need " +
            std::to_string(p_.init_min_inliers);
    return r;
  }
  // Scale: the median depth in the second camera becomes map_scale.
  std::vector<double> z_cur;
  for (const Vec3& X : best.points_ref) z_cur.push_back((best_T * X).z());
  const double scale = p_.map_scale / median(z_cur);
  r.T_cur_ref = SE3(best_T.rotation(), best_T.translation() * scale);
  for (size_t j = 0; j < best.tracks.size(); ++j) {
    const size_t i = size_t(best.tracks[j]);
    // SVO keeps the points whose pixels lie 10 px inside both images.
    if (!cam.isInFrame(px_ref_[i], 10) || !cam.isInFrame(px_cur_[i], 10)) continue;
    r.px_ref.push_back(px_ref_[i]);
    r.px_cur.push_back(px_cur_[i]);
    r.points_ref.push_back(best.points_ref[j] * scale);
  }
  r.kind = KltInitResult::Kind::Success;
  return r;
}

}  // namespace cnnsvo::tracking
