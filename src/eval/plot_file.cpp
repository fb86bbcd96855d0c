#include "cnnsvo/eval/plot_file.hpp"

#include <opencv2/imgcodecs.hpp>

#include "cnnsvo/error.hpp"

namespace cnnsvo::eval {

void writePlot(const std::string& path, const cv::Mat& image) {
  bool ok = false;
  try {
    ok = cv::imwrite(path, image);
  } catch (const cv::Exception&) {
    ok = false;
  }
  if (!ok) throw InputError(path, "plot", "a writable .png path");
}

}  // namespace cnnsvo::eval
