#pragma once
// What the plots share: a "nice" axis tick step, the legend box, and writing the drawn image
// (one place for the PNG encoder's failure modes, a false return or an exception for an unknown
// extension, both reported as the path's input error).
#include <string>
#include <vector>

#include <opencv2/core.hpp>

namespace cnnsvo::eval {

// A tick step of 1, 2 or 5 times a power of ten giving about `ticks` ticks over `range`.
double niceTickStep(double range, int ticks);
// A tick label for `v` with as many decimals as the step needs (none from 1 up, at most 3).
std::string formatTick(double v, double step);

struct LegendEntry {
  std::string label;
  cv::Scalar colour;
};
// A line swatch and the label of each entry in a white box as wide as the longest label, in the
// corner of `plot_box` where it hides the least of what is already drawn (call it last).
void drawLegend(cv::Mat& img, const std::vector<LegendEntry>& entries, const cv::Rect& plot_box);
// Pixels from a plot box's top edge to the bottom of a legend of `entries` placed in a top
// corner: a plot that keeps its data below this leaves the legend nothing to hide.
int legendDepth(size_t entries);
// Width in pixels of `text` in the plots' font (Hershey simplex, thickness 1) at `scale`.
int textWidth(const std::string& text, double scale);
// The font scale, at most `scale`, at which `text` fits in `width` pixels (a title naming two
// long file names); no smaller than 0.35, where it is cut instead.
double fittingScale(const std::string& text, double scale, int width);

// Throws InputError(path, "plot", ...) when the image cannot be written there.
void writePlot(const std::string& path, const cv::Mat& image);

// A program's plot option, checked before its work: InputError(option, path, ...) unless `path`
// ends in .png, in any case (writePlot writes PNG whatever the name says), in a folder that
// exists (a typo there would otherwise fail after the work, its figures printed for nothing).
void requirePlotPath(const std::string& path, const std::string& option);

}  // namespace cnnsvo::eval
