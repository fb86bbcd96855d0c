#pragma once
// What the plots share: a "nice" axis tick step, and writing the drawn image (one place for the
// PNG encoder's failure modes, a false return or an exception for an unknown extension, both
// reported as the path's input error).
#include <string>

#include <opencv2/core.hpp>

namespace cnnsvo::eval {

// A tick step of 1, 2 or 5 times a power of ten giving about `ticks` ticks over `range`.
double niceTickStep(double range, int ticks);

// Throws InputError(path, "plot", ...) when the image cannot be written there.
void writePlot(const std::string& path, const cv::Mat& image);

}  // namespace cnnsvo::eval
