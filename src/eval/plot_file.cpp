#include "cnnsvo/eval/plot_file.hpp"

#include <algorithm>
#include <cctype>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "cnnsvo/error.hpp"
#include "cnnsvo/io/image_loading.hpp"

namespace cnnsvo::eval {

double niceTickStep(double range, int ticks) {
  const double raw = range / double(ticks);
  const double power = std::pow(10.0, std::floor(std::log10(raw)));
  for (double m : {1.0, 2.0, 5.0})
    if (m * power >= raw) return m * power;
  return 10.0 * power;
}

std::string formatTick(double v, double step) {
  if (std::abs(v) < 1e-9 * step) v = 0.0;  // no "-0"
  char buf[32];
  std::snprintf(buf, sizeof buf, step >= 1 ? "%.0f" : step >= 0.1 ? "%.1f" : step >= 0.01 ? "%.2f" : "%.3f", v);
  return buf;
}

namespace {
// Pixels of `area` that something was drawn on: neither the white ground nor the light grid.
int inkedPixels(const cv::Mat& img, const cv::Rect& area) {
  int n = 0;
  for (int y = area.y; y < area.y + area.height; ++y)
    for (int x = area.x; x < area.x + area.width; ++x) {
      const cv::Vec3b p = img.at<cv::Vec3b>(y, x);
      n += std::min({p[0], p[1], p[2]}) < 200;
    }
  return n;
}
}  // namespace

namespace {
constexpr int kLegendLine = 24, kLegendPad = 8, kLegendMargin = 8;
int legendHeight(size_t entries) { return 2 * kLegendPad + kLegendLine * int(entries) - 8; }
}  // namespace

int legendDepth(size_t entries) { return kLegendMargin + legendHeight(entries); }

int textWidth(const std::string& text, double scale) {
  int baseline = 0;
  return cv::getTextSize(text, cv::FONT_HERSHEY_SIMPLEX, scale, 1, &baseline).width;
}

double fittingScale(const std::string& text, double scale, int width) {
  const int w = textWidth(text, scale);
  return w <= width ? scale : std::max(0.35, scale * double(width) / double(w));
}

void drawLegend(cv::Mat& img, const std::vector<LegendEntry>& entries, const cv::Rect& plot_box) {
  constexpr double kFontScale = 0.55;
  constexpr int kLine = kLegendLine, kSwatch = 30, kGap = 10, kPad = kLegendPad, kMargin = kLegendMargin;
  int widest = 0;
  for (const auto& e : entries) {
    widest = std::max(widest, textWidth(e.label, kFontScale));
  }
  const int w = widest + kSwatch + kGap + 2 * kPad, h = legendHeight(entries.size());
  // The corner of the plot where the box hides the least of what is drawn (top right on a tie).
  const int left = plot_box.x + kMargin, right = plot_box.x + plot_box.width - kMargin - w;
  const int top = plot_box.y + kMargin, bottom = plot_box.y + plot_box.height - kMargin - h;
  cv::Rect box(right, top, w, h);
  int least = -1;
  for (const cv::Point corner : {cv::Point(right, top), cv::Point(left, top), cv::Point(right, bottom),
                                 cv::Point(left, bottom)}) {
    const cv::Rect candidate = cv::Rect(corner.x, corner.y, w, h) & cv::Rect(0, 0, img.cols, img.rows);
    const int hidden = inkedPixels(img, candidate);
    if (least < 0 || hidden < least) {
      least = hidden;
      box = candidate;
    }
  }
  cv::rectangle(img, box, cv::Scalar(255, 255, 255), cv::FILLED);
  cv::rectangle(img, box, cv::Scalar(200, 200, 200), 1);
  int y = box.y + kPad + 14;
  for (const auto& e : entries) {
    cv::line(img, {box.x + kPad, y - 5}, {box.x + kPad + kSwatch, y - 5}, e.colour, 3);
    cv::putText(img, e.label, {box.x + kPad + kSwatch + kGap, y}, cv::FONT_HERSHEY_SIMPLEX, kFontScale,
                cv::Scalar(40, 40, 40), 1, cv::LINE_AA);
    y += kLine;
  }
}

void writePlot(const std::string& path, const cv::Mat& image) { io::writePng(path, image, "plot"); }

void requirePlotPath(const std::string& path, const std::string& option) {
  namespace fs = std::filesystem;
  std::string ext = fs::path(path).extension().string();
  std::transform(ext.begin(), ext.end(), ext.begin(), [](unsigned char c) { return char(std::tolower(c)); });
  if (ext != ".png") throw InputError(option, path, "a file name ending in .png");
  const fs::path folder = fs::absolute(path).parent_path();
  std::error_code ec;
  if (!fs::is_directory(folder, ec))
    throw InputError(option, path, "a file in an existing folder (" + folder.string() + " is not one)");
  if (fs::is_directory(path, ec)) throw InputError(option, path, "a file (it is a folder)");
}

}  // namespace cnnsvo::eval
