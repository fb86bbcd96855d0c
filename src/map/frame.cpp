#include "cnnsvo/map/frame.hpp"

#include <cmath>

#include <algorithm>
#include <stdexcept>
#include <string>

namespace cnnsvo::map {

Frame::Frame(int id, double timestamp, std::shared_ptr<const geometry::PinholeCamera> camera,
             const cv::Mat& image, int pyramid_levels)
    : id_(id), timestamp_(timestamp), camera_(std::move(camera)) {
  if (image.type() != CV_8UC1 || image.cols != camera_->width() || image.rows != camera_->height())
    throw std::invalid_argument("frame " + std::to_string(id) + ": expected an 8-bit grey image of " +
                                std::to_string(camera_->width()) + "x" +
                                std::to_string(camera_->height()) + ", found " +
                                std::to_string(image.cols) + "x" + std::to_string(image.rows) +
                                (image.type() == CV_8UC1 ? "" : " (not CV_8UC1)"));
  pyramid_ = image::buildPyramid(image, pyramid_levels);
}

Feature& Frame::addFeature(const geometry::Vec2& px, int level, double score) {
  Feature f;
  f.px = px;
  f.bearing = camera_->unproject(px);
  f.level = level;
  f.score = score;
  features_.push_back(std::move(f));
  return features_.back();
}

int Frame::pointCount() const {
  int n = 0;
  for (const Feature& f : features_) n += f.point && f.point->type != PointType::Deleted;
  return n;
}

std::optional<Frame::SceneDepth> Frame::sceneDepth() const {
  std::vector<double> z;
  for (const Feature& f : features_)
    if (f.point && f.point->type != PointType::Deleted) {
      // A point behind the camera (moved there by BA) would make the minimum, and with it the
      // seeds' z_range = 1 / d_min, negative.
      const double depth = (T_cam_world_ * f.point->position_world).z();
      if (depth > 0 && std::isfinite(depth)) z.push_back(depth);
    }
  if (z.empty()) return std::nullopt;
  std::nth_element(z.begin(), z.begin() + long(z.size() / 2), z.end());
  SceneDepth d;
  d.median = z[z.size() / 2];
  d.min = *std::min_element(z.begin(), z.end());
  return d;
}

void Frame::updateKeyPoints() {
  // Slot 0: closest to the principal point; slots 1-4: the quadrants (left-top, right-top,
  // left-bottom, right-bottom), each the feature farthest from the centre. SVO compares the
  // bottom quadrants' u against cv instead of cu; here both use the right axis.
  const double cu = camera_->cx(), cv = camera_->cy();
  std::vector<int> slot(5, -1);
  std::vector<double> best(5, 0.0);
  for (int i = 0; i < int(features_.size()); ++i) {
    const Feature& f = features_[size_t(i)];
    if (!f.observesMapPoint()) continue;
    const double du = f.px.x() - cu, dv = f.px.y() - cv;
    const double r2 = du * du + dv * dv;
    if (slot[0] < 0 || r2 < best[0]) slot[0] = i, best[0] = r2;
    const int q = 1 + (du >= 0 ? 1 : 0) + (dv >= 0 ? 2 : 0);
    if (slot[size_t(q)] < 0 || r2 > best[size_t(q)]) slot[size_t(q)] = i, best[size_t(q)] = r2;
  }
  key_points_.clear();
  for (int s : slot)
    if (s >= 0 && std::find(key_points_.begin(), key_points_.end(), s) == key_points_.end())
      key_points_.push_back(s);
}

void Frame::refreshDeadKeyPoints() {
  if (std::any_of(key_points_.begin(), key_points_.end(),
                  [&](int i) { return !features_[size_t(i)].observesMapPoint(); }))
    updateKeyPoints();
}

}  // namespace cnnsvo::map
