#include "cnnsvo/eval/convergence_plot.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <opencv2/imgproc.hpp>

#include "cnnsvo/error.hpp"
#include "cnnsvo/eval/plot_file.hpp"

namespace cnnsvo::eval {

namespace {
constexpr int kWidth = 1200, kHeight = 560;
constexpr int kTop = 70, kBottom = 70, kPanelGap = 90, kLeft = 80, kRight = 30;
const cv::Scalar kInk(40, 40, 40), kGrid(225, 225, 225);

void text(cv::Mat& img, const std::string& s, cv::Point at, double scale = 0.5) {
  cv::putText(img, s, at, cv::FONT_HERSHEY_SIMPLEX, scale, kInk, 1, cv::LINE_AA);
}

// A panel's frame: pixel rectangle and the value range of its y axis, with percent ticks.
struct Panel {
  cv::Rect box;
  double y_max;
  int columns;  // x positions 0..columns-1, centred in equal slots
  double slot() const { return double(box.width) / columns; }
  double x(double column) const { return box.x + (column + 0.5) * slot(); }
  double y(double value) const { return box.y + box.height * (1.0 - std::min(value, y_max) / y_max); }
};

void drawAxes(cv::Mat& img, const Panel& p, const std::string& title, const std::string& x_label,
              int first_column_value) {
  const double step = niceTickStep(p.y_max, 5);
  for (double v = 0; v <= p.y_max * 1.0001; v += step) {
    const int y = int(std::lround(p.y(v)));
    cv::line(img, {p.box.x, y}, {p.box.x + p.box.width, y}, kGrid, 1);
    char buf[32];
    std::snprintf(buf, sizeof buf, step >= 0.01 ? "%.0f %%" : "%.1f %%", 100 * v);
    text(img, buf, {p.box.x - 70, y + 5});
  }
  for (int c = 0; c < p.columns; ++c)
    text(img, std::to_string(first_column_value + c), {int(p.x(c)) - 5, p.box.y + p.box.height + 22});
  cv::rectangle(img, p.box, kInk, 1);
  text(img, x_label, {p.box.x + p.box.width / 2 - 60, p.box.y + p.box.height + 50}, 0.6);
  text(img, title, {p.box.x, p.box.y - 12}, 0.6);
}

void dashedLine(cv::Mat& img, cv::Point2d a, cv::Point2d b, const cv::Scalar& colour) {
  const double length = std::hypot(b.x - a.x, b.y - a.y);
  const int dashes = std::max(1, int(length / 12));
  for (int i = 0; i < dashes; i += 2) {
    const double t0 = double(i) / dashes, t1 = double(i + 1) / dashes;
    cv::line(img, a + (b - a) * t0, a + (b - a) * t1, colour, 2, cv::LINE_AA);
  }
}
}  // namespace

void plotConvergence(const std::string& path, const std::vector<ConvergencePlotSeries>& series,
                     const std::string& title) {
  if (series.empty() || series.front().converged_share.empty() || series.front().error.empty())
    throw InputError(path, "plot", "at least one prior with convergence figures");
  const int updates = int(series.front().converged_share.size());
  double share_max = 0.05, value_max = 0.01;
  for (const auto& s : series) {
    for (double v : s.converged_share) share_max = std::max(share_max, v);
    for (double v : s.error) value_max = std::max(value_max, v);
    for (double v : s.sigma) value_max = std::max(value_max, v);
  }
  const int panel_w = (kWidth - kLeft - kRight - kPanelGap) / 2, panel_h = kHeight - kTop - kBottom;
  const Panel bars{{kLeft, kTop, panel_w, panel_h}, share_max * 1.1, updates};
  const Panel curves{{kLeft + panel_w + kPanelGap, kTop, panel_w, panel_h}, value_max * 1.1,
                     int(series.front().error.size())};

  cv::Mat img(kHeight, kWidth, CV_8UC3, cv::Scalar(255, 255, 255));
  text(img, title, {kLeft, 30}, 0.7);
  drawAxes(img, bars, "seeds converged after k updates", "updates k", 1);
  drawAxes(img, curves, "error (solid) and sigma (dashed) after k updates", "updates k", 0);

  const double bar_w = bars.slot() * 0.8 / double(series.size());
  int legend_y = kTop + 25;
  for (size_t n = 0; n < series.size(); ++n) {
    const auto& s = series[n];
    const cv::Scalar colour(s.b, s.g, s.r);
    for (size_t k = 0; k < s.converged_share.size() && int(k) < updates; ++k) {
      const double x0 = bars.x(double(k)) - 0.4 * bars.slot() + double(n) * bar_w;
      cv::rectangle(img, cv::Point(int(x0), int(bars.y(s.converged_share[k]))),
                    cv::Point(int(x0 + bar_w) - 1, bars.box.y + bars.box.height), colour, cv::FILLED);
    }
    for (size_t k = 1; k < s.error.size() && k < s.sigma.size(); ++k) {
      // A step no seed reached (NaN) has no point: the curve ends before it (int(NaN) pixel
      // coordinates are undefined behaviour).
      if (!std::isfinite(s.error[k - 1] + s.error[k] + s.sigma[k - 1] + s.sigma[k])) continue;
      const double x0 = curves.x(double(k - 1)), x1 = curves.x(double(k));
      cv::line(img, {int(x0), int(curves.y(s.error[k - 1]))}, {int(x1), int(curves.y(s.error[k]))},
               colour, 2, cv::LINE_AA);
      dashedLine(img, {x0, curves.y(s.sigma[k - 1])}, {x1, curves.y(s.sigma[k])}, colour);
    }
    const int lx = bars.box.x + bars.box.width - 190;
    cv::rectangle(img, {lx, legend_y - 12}, {lx + 24, legend_y}, colour, cv::FILLED);
    text(img, s.label, {lx + 32, legend_y});
    legend_y += 24;
  }
  writePlot(path, img);
}

}  // namespace cnnsvo::eval
