#include "cnnsvo/map/frame.hpp"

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

}  // namespace cnnsvo::map
