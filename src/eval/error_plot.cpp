#include "cnnsvo/eval/error_plot.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <opencv2/imgproc.hpp>

#include "cnnsvo/error.hpp"
#include "cnnsvo/eval/plot_file.hpp"
#include "cnnsvo/statistics.hpp"

namespace cnnsvo::eval {

namespace {
constexpr int kWidth = 1000, kHeight = 480;
constexpr int kLeft = 90, kRight = 30, kTop = 60, kBottom = 70;
const cv::Scalar kInk(40, 40, 40), kGrid(225, 225, 225);

void text(cv::Mat& img, const std::string& s, cv::Point at, double scale = 0.5) {
  cv::putText(img, s, at, cv::FONT_HERSHEY_SIMPLEX, scale, kInk, 1, cv::LINE_AA);
}

// Three significant digits: 0.0053 m is not 0.005 m.
std::string metres(double v) {
  char buf[32];
  std::snprintf(buf, sizeof buf, "%.3g m", v);
  return buf;
}

// The index ranges [first, last] to draw as one line each, split at the curve's breaks.
std::vector<std::pair<size_t, size_t>> unbrokenRuns(const ErrorCurve& c) {
  std::vector<std::pair<size_t, size_t>> runs;
  size_t first = 0;
  for (const size_t b : c.breaks) {
    runs.push_back({first, b - 1});
    first = b;
  }
  runs.push_back({first, c.error_m.size() - 1});
  return runs;
}

void validate(const std::string& path, const std::vector<ErrorCurve>& curves) {
  if (curves.empty()) throw InputError(path, "plot", "at least one error curve");
  for (const auto& c : curves) {
    if (c.error_m.empty()) throw InputError(path, "plot: " + c.label, "at least one error");
    if (c.distance_m.size() != c.error_m.size())
      throw InputError(path, "plot: " + c.label, "as many distances as errors (" +
                                                     std::to_string(c.distance_m.size()) + " and " +
                                                     std::to_string(c.error_m.size()) + ")");
    for (size_t k = 0; k < c.breaks.size(); ++k)
      if (c.breaks[k] == 0 || c.breaks[k] >= c.error_m.size() || (k > 0 && c.breaks[k] <= c.breaks[k - 1]))
        throw InputError(path, "plot: " + c.label, "breaks ascending within 1.." + std::to_string(c.error_m.size() - 1));
    for (size_t i = 0; i < c.error_m.size(); ++i)
      if (!std::isfinite(c.error_m[i]) || !std::isfinite(c.distance_m[i]))
        throw InputError(path, "plot: " + c.label, "finite distances and errors (value " +
                                                       std::to_string(i) + " is not)");
  }
}
}  // namespace

std::vector<double> distanceAlongPath(const std::vector<geometry::SE3>& poses) {
  std::vector<double> d(poses.size(), 0.0);
  for (size_t i = 1; i < poses.size(); ++i)
    d[i] = d[i - 1] + (poses[i].translation() - poses[i - 1].translation()).norm();
  return d;
}

std::vector<size_t> associationGaps(const Association& association) {
  const auto unitSteps = [](const std::vector<size_t>& index) {
    std::vector<double> steps;
    for (size_t k = 1; k < index.size(); ++k) steps.push_back(double(index[k]) - double(index[k - 1]));
    return steps.empty() || median(steps) <= 1.0;
  };
  const bool est_sparse = unitSteps(association.est), ref_sparse = unitSteps(association.ref);
  std::vector<size_t> gaps;
  for (size_t k = 1; k < association.size(); ++k) {
    // Three or more poses without a partner: one or two missing (a motion-capture frame lost
    // here and there) would chop the line into dots.
    const bool est_skips = association.est[k] > association.est[k - 1] + 3;
    const bool ref_skips = association.ref[k] > association.ref[k - 1] + 3;
    if ((est_sparse && est_skips) || (ref_sparse && ref_skips)) gaps.push_back(k);
  }
  return gaps;
}

ErrorCurve errorCurve(const AlignedPair& pair, const std::string& label, int b, int g, int r) {
  return {label, distanceAlongPath(pair.ref), absoluteErrors(pair), b, g, r, associationGaps(pair.association)};
}

void plotErrorAlongPath(const std::string& path, const std::vector<ErrorCurve>& curves,
                        const std::string& title) {
  validate(path, curves);
  double x_max = 1e-9, y_max = 1e-6;
  for (const auto& c : curves) {
    x_max = std::max(x_max, *std::max_element(c.distance_m.begin(), c.distance_m.end()));
    y_max = std::max(y_max, *std::max_element(c.error_m.begin(), c.error_m.end()));
  }
  const cv::Rect box(kLeft, kTop, kWidth - kLeft - kRight, kHeight - kTop - kBottom);
  // The highest error below the frame (10 % at least) and below the legend, which goes in a top
  // corner: wherever a spike stands, the legend hides none of it.
  const int free_top = std::min(legendDepth(curves.size()) + 8, box.height / 2);  // many curves: half
  y_max *= std::max(1.1, double(box.height) / double(box.height - free_top));
  const auto toPixel = [&](double x, double y) {
    return cv::Point2d(box.x + box.width * x / x_max, box.y + box.height * (1.0 - y / y_max));
  };

  cv::Mat img(kHeight, kWidth, CV_8UC3, cv::Scalar(255, 255, 255));
  const double x_step = niceTickStep(x_max, 8), y_step = niceTickStep(y_max, 5);
  for (double v = 0; v <= x_max * 1.0001; v += x_step) {
    const int x = int(std::lround(toPixel(v, 0).x));
    cv::line(img, {x, box.y}, {x, box.y + box.height}, kGrid, 1);
    text(img, formatTick(v, x_step), {x - 14, box.y + box.height + 22});
  }
  for (double v = 0; v <= y_max * 1.0001; v += y_step) {
    const int y = int(std::lround(toPixel(0, v).y));
    cv::line(img, {box.x, y}, {box.x + box.width, y}, kGrid, 1);
    text(img, formatTick(v, y_step), {8, y + 5});
  }
  cv::rectangle(img, box, kInk, 1);
  text(img, "distance along the reference [m]", {kWidth / 2 - 130, kHeight - 20}, 0.6);
  text(img, "position error [m]", {8, kTop - 12}, 0.6);
  const double title_scale = fittingScale(title, 0.6, kWidth - 16);
  const int title_w = textWidth(title, title_scale);
  text(img, title, {std::max(8, kWidth / 2 - title_w / 2), 26}, title_scale);

  std::vector<LegendEntry> legend;
  for (const auto& c : curves) {
    const cv::Scalar colour(c.b, c.g, c.r);
    for (const auto& [first, last] : unbrokenRuns(c)) {
      std::vector<cv::Point> poly;
      for (size_t i = first; i <= last; ++i) {
        const auto p = toPixel(c.distance_m[i], c.error_m[i]);
        poly.emplace_back(int(std::lround(p.x)), int(std::lround(p.y)));
      }
      if (poly.size() == 1) cv::circle(img, poly.front(), 2, colour, cv::FILLED, cv::LINE_AA);
      cv::polylines(img, poly, false, colour, 2, cv::LINE_AA);
    }
    // The median as a dashed line across the plot.
    const double m = median(c.error_m);
    const int y = int(std::lround(toPixel(0, m).y));
    for (int x = box.x; x < box.x + box.width; x += 16) cv::line(img, {x, y}, {std::min(x + 8, box.x + box.width), y}, colour, 1);
    legend.push_back({c.label + ": median " + metres(m), colour});
  }
  drawLegend(img, legend, box);
  writePlot(path, img);
}

}  // namespace cnnsvo::eval
