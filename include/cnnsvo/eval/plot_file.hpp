#pragma once
// Writing a drawn plot: one place for the PNG encoder's failure modes (a false return, or an
// exception for an unknown extension), both reported as the path's input error.
#include <string>

#include <opencv2/core.hpp>

namespace cnnsvo::eval {

// Throws InputError(path, "plot", ...) when the image cannot be written there.
void writePlot(const std::string& path, const cv::Mat& image);

}  // namespace cnnsvo::eval
