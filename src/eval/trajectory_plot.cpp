#include "cnnsvo/eval/trajectory_plot.hpp"

#include <algorithm>
#include <cmath>
#include <opencv2/imgproc.hpp>

#include "cnnsvo/error.hpp"
#include "cnnsvo/eval/plot_file.hpp"

namespace cnnsvo::eval {

namespace {
constexpr int kWidth = 1000, kHeight = 860;
constexpr int kLeft = 90, kRight = 30, kTop = 60, kBottom = 70;

// Axes of largest spread of the first series, in index order (e.g. {0, 2} = x-z).
std::pair<int, int> dominantAxes(const std::vector<geometry::Vec3>& p) {
  geometry::Vec3 lo = geometry::Vec3::Constant(1e300), hi = -lo;
  for (const auto& v : p) {
    lo = lo.cwiseMin(v);
    hi = hi.cwiseMax(v);
  }
  const geometry::Vec3 extent = hi - lo;
  // The camera's y points down: on a tie (one pose, a drive on a flat road's straight line) it
  // is the axis left out, and the view is the ground plane x-z.
  int smallest = 1;
  for (int a : {0, 2})
    if (extent[a] < extent[smallest]) smallest = a;
  const int a0 = smallest == 0 ? 1 : 0;
  const int a1 = smallest == 2 ? 1 : 2;
  return {a0, a1};
}

}  // namespace

void plotTopView(const std::string& path, const std::vector<PlotSeries>& series,
                 const std::string& title) {
  if (series.empty() || series.front().positions.empty())
    throw InputError(path, "plot", "at least one trajectory with poses");
  const auto [ax, ay] = dominantAxes(series.front().positions);
  const char* names = "xyz";

  double x0 = 1e300, x1 = -1e300, y0 = 1e300, y1 = -1e300;
  // The lines decide the extent; crosses (lost frames' guessed poses, which can run away over a
  // long loss) are drawn where they fall inside it.
  for (const auto& s : series) {
    if (s.crosses) continue;
    for (const auto& p : s.positions) {
      x0 = std::min(x0, p[ax]);
      x1 = std::max(x1, p[ax]);
      y0 = std::min(y0, p[ay]);
      y1 = std::max(y1, p[ay]);
    }
  }
  // Equal scale on both axes so shapes are not distorted; pad by 5 %.
  const double plot_w = kWidth - kLeft - kRight, plot_h = kHeight - kTop - kBottom;
  // A single pose, or a few within a millimetre, spans a metre: over a nanometre the ticks all
  // read alike (24.940). Any larger spread is drawn as it is.
  const bool a_point = std::max(x1 - x0, y1 - y0) < 1e-3;
  double span = std::max({(x1 - x0) / plot_w, (y1 - y0) / plot_h, a_point ? 1.0 / std::min(plot_w, plot_h) : 0.0}) * 1.1;
  const double cx = 0.5 * (x0 + x1), cy = 0.5 * (y0 + y1);
  auto toPixel = [&](double x, double y) {
    return cv::Point2d(kLeft + plot_w / 2 + (x - cx) / span, kTop + plot_h / 2 - (y - cy) / span);
  };

  cv::Mat img(kHeight, kWidth, CV_8UC3, cv::Scalar(255, 255, 255));
  const double step = niceTickStep(std::max(plot_w, plot_h) * span, 8);
  const cv::Scalar grid(225, 225, 225), ink(40, 40, 40);
  const double xmin = cx - plot_w / 2 * span, xmax = cx + plot_w / 2 * span;
  const double ymin = cy - plot_h / 2 * span, ymax = cy + plot_h / 2 * span;
  for (double v = std::ceil(xmin / step) * step; v <= xmax; v += step) {
    const auto p = toPixel(v, 0);
    cv::line(img, {int(p.x), kTop}, {int(p.x), kHeight - kBottom}, grid, 1);
    cv::putText(img, formatTick(v, step), {int(p.x) - 18, kHeight - kBottom + 22},
                cv::FONT_HERSHEY_SIMPLEX, 0.5, ink, 1, cv::LINE_AA);
  }
  for (double v = std::ceil(ymin / step) * step; v <= ymax; v += step) {
    const auto p = toPixel(0, v);
    cv::line(img, {kLeft, int(p.y)}, {kWidth - kRight, int(p.y)}, grid, 1);
    cv::putText(img, formatTick(v, step), {8, int(p.y) + 5}, cv::FONT_HERSHEY_SIMPLEX, 0.5, ink,
                1, cv::LINE_AA);
  }
  cv::rectangle(img, {kLeft, kTop}, {kWidth - kRight, kHeight - kBottom}, ink, 1);
  cv::putText(img, std::string(1, names[ax]) + " [m]", {kWidth / 2 - 20, kHeight - 20},
              cv::FONT_HERSHEY_SIMPLEX, 0.7, ink, 1, cv::LINE_AA);
  cv::putText(img, std::string(1, names[ay]) + " [m]", {8, kTop - 12}, cv::FONT_HERSHEY_SIMPLEX,
              0.7, ink, 1, cv::LINE_AA);
  cv::putText(img, title, {kLeft, 30}, cv::FONT_HERSHEY_SIMPLEX, fittingScale(title, 0.7, kWidth - kLeft - 10), ink,
              1, cv::LINE_AA);
  cv::putText(img, "dots: where each line starts", {kWidth - kRight - 250, kHeight - 20}, cv::FONT_HERSHEY_SIMPLEX,
              0.5, ink, 1, cv::LINE_AA);

  // Each series is drawn narrower than the one before (the reference widest), so a later one
  // that follows an earlier one closely leaves its edges visible instead of covering it.
  int thickness = 5;
  for (const auto& s : series) {
    const cv::Scalar colour(s.b, s.g, s.r);
    if (s.crosses) {
      for (const auto& p : s.positions) {
        const auto q = toPixel(p[ax], p[ay]);
        if (q.x < kLeft + 6 || q.x > kWidth - kRight - 6 || q.y < kTop + 6 || q.y > kHeight - kBottom - 6) continue;
        cv::line(img, q + cv::Point2d(-6, -6), q + cv::Point2d(6, 6), colour, 2, cv::LINE_AA);
        cv::line(img, q + cv::Point2d(-6, 6), q + cv::Point2d(6, -6), colour, 2, cv::LINE_AA);
      }
      continue;
    }
    std::vector<cv::Point> poly;
    poly.reserve(s.positions.size());
    for (const auto& p : s.positions) {
      const auto q = toPixel(p[ax], p[ay]);
      poly.emplace_back(int(std::lround(q.x)), int(std::lround(q.y)));
    }
    cv::polylines(img, poly, false, colour, thickness, cv::LINE_AA);
    thickness = std::max(1, thickness - 2);
    if (!poly.empty()) cv::circle(img, poly.front(), 5, colour, cv::FILLED, cv::LINE_AA);
  }
  std::vector<LegendEntry> legend;
  for (const auto& s : series) legend.push_back({s.label, cv::Scalar(s.b, s.g, s.r)});
  drawLegend(img, legend, cv::Rect(kLeft, kTop, kWidth - kLeft - kRight, kHeight - kTop - kBottom));
  writePlot(path, img);
}

}  // namespace cnnsvo::eval
