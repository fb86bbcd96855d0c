#include "cnnsvo/eval/convergence_plot.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <opencv2/imgproc.hpp>

#include "cnnsvo/error.hpp"
#include "cnnsvo/eval/plot_file.hpp"

namespace cnnsvo::eval {

namespace {
constexpr int kWidth = 1560, kHeight = 640;
constexpr int kTop = 100, kBottom = 105, kPanelGap = 95, kLeft = 80, kRight = 40;
const cv::Scalar kInk(40, 40, 40), kGrid(225, 225, 225), kFaintGrid(242, 242, 242);

cv::Scalar colourOf(const unsigned char (&bgr)[3]) { return cv::Scalar(bgr[0], bgr[1], bgr[2]); }

void text(cv::Mat& img, const std::string& s, cv::Point at, double scale = 0.5, const cv::Scalar& ink = kInk) {
  cv::putText(img, s, at, cv::FONT_HERSHEY_SIMPLEX, scale, ink, 1, cv::LINE_AA);
}

std::string percent(double share) {
  char buf[32];
  std::snprintf(buf, sizeof buf, share >= 0.1 || share == 0 ? "%.0f %%" : "%.1f %%", 100 * share);
  return buf;
}

// A panel's frame: pixel rectangle, its columns (x positions 0..columns-1, centred in equal
// slots) and its y axis, linear from 0 or logarithmic from y_min.
struct Panel {
  cv::Rect box;
  double y_max;
  int columns;
  bool log = false;
  double y_min = 0;
  double slot() const { return double(box.width) / columns; }
  double x(double column) const { return box.x + (column + 0.5) * slot(); }
  double fraction(double value) const {  // 0 at the bottom, 1 at the top
    if (!log) return std::clamp(value, 0.0, y_max) / y_max;
    const double v = std::clamp(value, y_min, y_max);
    return (std::log10(v) - std::log10(y_min)) / (std::log10(y_max) - std::log10(y_min));
  }
  double y(double value) const { return box.y + box.height * (1.0 - fraction(value)); }
};

// A log axis' decade as a percentage with the digits it needs: 0.01 %, 0.1 %, 1 %, 10 %, 100 %.
std::string decadePercent(double share) {
  char buf[32];
  std::snprintf(buf, sizeof buf, "%.*f %%", std::max(0, -int(std::floor(std::log10(100 * share) + 1e-9))), 100 * share);
  return buf;
}

void drawYTick(cv::Mat& img, const Panel& p, double v, const cv::Scalar& grid, bool label) {
  const int y = int(std::lround(p.y(v)));
  cv::line(img, {p.box.x, y}, {p.box.x + p.box.width, y}, grid, 1);
  if (label) text(img, p.log ? decadePercent(v) : percent(v), {p.box.x - 70, y + 5});
}

void drawYAxis(cv::Mat& img, const Panel& p) {
  if (!p.log) {
    const double step = niceTickStep(p.y_max, 5);
    for (double v = 0; v <= p.y_max * 1.0001; v += step) drawYTick(img, p, v, kGrid, true);
    return;
  }
  for (double decade = p.y_min; decade <= p.y_max * 1.0001; decade *= 10) {
    drawYTick(img, p, decade, kGrid, true);
    for (double m : {2.0, 5.0})
      if (m * decade < p.y_max) drawYTick(img, p, m * decade, kFaintGrid, false);
  }
}

// Every how many columns a label fits: with many updates (--updates 25) the slots are narrower
// than their numbers.
int labelStride(const Panel& p, int label_px) { return std::max(1, int(std::ceil((label_px + 6) / p.slot()))); }

void drawFrame(cv::Mat& img, const Panel& p, const std::string& title, const std::vector<std::string>& columns) {
  drawYAxis(img, p);
  int widest = 0;
  for (const auto& label : columns) widest = std::max(widest, textWidth(label, 0.5));
  const int stride = labelStride(p, widest);
  for (int c = 0; c < p.columns && c < int(columns.size()); c += stride) {
    text(img, columns[size_t(c)], {int(p.x(c)) - textWidth(columns[size_t(c)], 0.5) / 2, p.box.y + p.box.height + 22});
  }
  cv::rectangle(img, p.box, kInk, 1);
  text(img, title, {p.box.x, p.box.y - 12}, 0.55);
}

void xLabel(cv::Mat& img, const Panel& p, const std::string& label, int below) {
  text(img, label, {p.box.x + p.box.width / 2 - textWidth(label, 0.55) / 2, p.box.y + p.box.height + below}, 0.55);
}

std::vector<std::string> numbered(int first, int count) {
  std::vector<std::string> labels;
  for (int c = 0; c < count; ++c) labels.push_back(std::to_string(first + c));
  return labels;
}

void dashedLine(cv::Mat& img, cv::Point2d a, cv::Point2d b, const cv::Scalar& colour) {
  const double length = std::hypot(b.x - a.x, b.y - a.y);
  const int dashes = std::max(1, int(length / 12));
  for (int i = 0; i < dashes; i += 2) {
    const double t0 = double(i) / dashes, t1 = double(i + 1) / dashes;
    cv::line(img, a + (b - a) * t0, a + (b - a) * t1, colour, 2, cv::LINE_AA);
  }
}

void checkShares(const std::string& path, const ConvergencePlotSeries& s) {
  const auto share = [&](double v, const char* what) {
    if (!(v >= 0 && v <= 1)) throw InputError(path, "plot", std::string("a ") + what + " share in [0, 1]");
  };
  for (double v : s.converged_share) share(v, "converged");
  share(s.accurate_share, "within-2 %");
  share(s.middle_share, "2-5 %");
  share(s.wrong_share, "wrong");
  if (s.accurate_share + s.middle_share + s.wrong_share > 1 + 1e-9)
    throw InputError(path, "plot", "outcome shares of " + s.label + " summing to at most 1");
}

// Speed: the share of all seeds converged after exactly k updates, grouped by k.
void drawSpeed(cv::Mat& img, const Panel& p, const std::vector<ConvergencePlotSeries>& series) {
  drawFrame(img, p, "seeds converged after k updates (of all seeds)", numbered(1, p.columns));
  xLabel(img, p, "updates k", 50);
  const double bar_w = p.slot() * 0.8 / double(series.size());
  std::vector<LegendEntry> legend;
  for (size_t n = 0; n < series.size(); ++n) {
    const auto& s = series[n];
    const cv::Scalar colour(s.b, s.g, s.r);
    for (size_t k = 0; k < s.converged_share.size() && int(k) < p.columns; ++k) {
      const double x0 = p.x(double(k)) - 0.4 * p.slot() + double(n) * bar_w;
      cv::rectangle(img, cv::Point(int(x0), int(p.y(s.converged_share[k]))),
                    cv::Point(int(x0 + bar_w) - 1, p.box.y + p.box.height), colour, cv::FILLED);
    }
    legend.push_back({s.label, colour});
  }
  drawLegend(img, legend, p.box);
}

// Outcome: each prior's seeds as one stacked bar, bottom up: within 2 %, 2-5 %, wrong, not
// converged; each segment's share written beside it.
void drawOutcome(cv::Mat& img, const Panel& p, const std::vector<ConvergencePlotSeries>& series) {
  std::vector<std::string> labels;
  for (const auto& s : series) labels.push_back(s.label);
  drawFrame(img, p, "outcome of every seed (depth error at convergence)", labels);
  for (size_t n = 0; n < series.size(); ++n) {
    const auto& s = series[n];
    const double unconverged = std::max(0.0, 1.0 - s.accurate_share - s.middle_share - s.wrong_share);
    const std::pair<double, cv::Scalar> segments[] = {{s.accurate_share, colourOf(OutcomeColours::accurate)},
                                                      {s.middle_share, colourOf(OutcomeColours::middle)},
                                                      {s.wrong_share, colourOf(OutcomeColours::wrong)},
                                                      {unconverged, colourOf(OutcomeColours::unconverged)}};
    const int x0 = int(p.x(double(n)) - 0.22 * p.slot()), x1 = int(p.x(double(n)) + 0.22 * p.slot());
    double below = 0;
    for (const auto& [share, colour] : segments) {
      const int top = int(std::lround(p.y(below + share))), bottom = int(std::lround(p.y(below)));
      if (bottom > top) cv::rectangle(img, cv::Point(x0, top), cv::Point(x1, bottom - 1), colour, cv::FILLED);
      if (share >= 0.03) text(img, percent(share), {x1 + 6, (top + bottom) / 2 + 5}, 0.45);
      below += share;
    }
  }
  // The key, under the column labels, in two rows.
  const std::pair<const char*, const unsigned char*> keys[] = {{"within 2 %", OutcomeColours::accurate},
                                                               {"2-5 %", OutcomeColours::middle},
                                                               {"wrong (over 5 %)", OutcomeColours::wrong},
                                                               {"not converged", OutcomeColours::unconverged}};
  for (int i = 0; i < 4; ++i) {
    const int x = p.box.x + (i % 2) * (p.box.width / 2), y = p.box.y + p.box.height + 50 + (i / 2) * 24;
    const unsigned char* c = keys[i].second;
    cv::rectangle(img, {x, y - 12}, {x + 22, y}, cv::Scalar(c[0], c[1], c[2]), cv::FILLED);
    text(img, keys[i].first, {x + 30, y});
  }
}

// The log axis' range, from a whole decade below every finite positive error and sigma.
std::pair<double, double> logRange(const std::vector<ConvergencePlotSeries>& series) {
  double lo = 1e300, hi = 0;
  for (const auto& s : series)
    for (const auto* values : {&s.error, &s.sigma})
      for (double v : *values)
        if (std::isfinite(v) && v > 0) {
          lo = std::min(lo, v);
          hi = std::max(hi, v);
        }
  if (hi <= 0) return {0.001, 1.0};
  lo = std::pow(10.0, std::floor(std::log10(std::max(lo, 1e-5))));
  // The top: the first 1, 2 or 5 times a power of ten above the largest value (a sigma of 159 %
  // gets 200 %, not 1000 %).
  const double power = std::pow(10.0, std::floor(std::log10(hi * 1.05)));
  double top = 10 * power;
  for (double m : {1.0, 2.0, 5.0})
    if (m * power >= hi * 1.05) {
      top = m * power;
      break;
    }
  return {lo, std::max(top, lo * 10)};
}

// Error and sigma after k updates; under each k the seeds behind it, per prior.
void drawCurves(cv::Mat& img, const Panel& p, const std::vector<ConvergencePlotSeries>& series) {
  drawFrame(img, p, "mean |error| (solid), sigma (dashed), relative", numbered(0, p.columns));
  std::vector<LegendEntry> legend;
  for (size_t n = 0; n < series.size(); ++n) {
    const auto& s = series[n];
    const cv::Scalar colour(s.b, s.g, s.r);
    for (size_t k = 1; k < s.error.size() && k < s.sigma.size(); ++k) {
      // A step no seed reached (NaN) has no point: the curve ends before it (int(NaN) pixel
      // coordinates are undefined behaviour).
      if (!std::isfinite(s.error[k - 1] + s.error[k] + s.sigma[k - 1] + s.sigma[k])) continue;
      const double x0 = p.x(double(k - 1)), x1 = p.x(double(k));
      cv::line(img, {int(x0), int(p.y(s.error[k - 1]))}, {int(x1), int(p.y(s.error[k]))}, colour, 2, cv::LINE_AA);
      dashedLine(img, {x0, p.y(s.sigma[k - 1])}, {x1, p.y(s.sigma[k])}, colour);
    }
    const int stride = labelStride(p, 8 * int(std::to_string(s.seeds_at.empty() ? 0 : s.seeds_at.front()).size()));
    for (size_t k = 0; k < s.seeds_at.size() && int(k) < p.columns; k += size_t(stride)) {
      const std::string count = std::to_string(s.seeds_at[k]);
      text(img, count, {int(p.x(double(k))) - textWidth(count, 0.4) / 2, p.box.y + p.box.height + 40 + int(n) * 15}, 0.4, colour);
    }
    legend.push_back({s.label, colour});
  }
  xLabel(img, p, "updates k (seeds behind each step)", 40 + int(series.size()) * 15 + 18);
  legend.push_back({"solid: mean |error|", kInk});
  legend.push_back({"dashed: mean sigma", kInk});
  drawLegend(img, legend, p.box);
}
}  // namespace

void plotConvergence(const std::string& path, const std::vector<ConvergencePlotSeries>& series,
                     const std::string& title, const std::string& subtitle) {
  if (series.empty() || series.front().converged_share.empty() || series.front().error.empty())
    throw InputError(path, "plot", "at least one prior with convergence figures");
  for (const auto& s : series) checkShares(path, s);
  const int updates = int(series.front().converged_share.size());
  double share_max = 0.05;
  for (const auto& s : series)
    for (double v : s.converged_share) share_max = std::max(share_max, v);
  const int panel_w = (kWidth - kLeft - kRight - 2 * kPanelGap) / 3, panel_h = kHeight - kTop - kBottom;
  const auto panelBox = [&](int i) { return cv::Rect(kLeft + i * (panel_w + kPanelGap), kTop, panel_w, panel_h); };
  auto [lo, hi] = logRange(series);
  // The curves' legend (the priors and the two line styles) goes in a top corner: the axis
  // reaches past the highest value by the legend's depth, so it hides no curve.
  const double free_top = double(legendDepth(series.size() + 2) + 8) / double(panel_h);
  hi = std::pow(10.0, std::log10(lo) + (std::log10(hi) - std::log10(lo)) / (1.0 - free_top));
  const Panel speed{panelBox(0), share_max * 1.1, updates};
  const Panel outcome{panelBox(1), 1.0, int(series.size())};
  const Panel curves{panelBox(2), hi, int(series.front().error.size()), true, lo};

  cv::Mat img(kHeight, kWidth, CV_8UC3, cv::Scalar(255, 255, 255));
  text(img, title, {kLeft, 32}, 0.7);
  if (!subtitle.empty()) text(img, subtitle, {kLeft, 58}, 0.5);
  drawSpeed(img, speed, series);
  drawOutcome(img, outcome, series);
  drawCurves(img, curves, series);
  writePlot(path, img);
}

}  // namespace cnnsvo::eval
