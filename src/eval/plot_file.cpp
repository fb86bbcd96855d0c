#include "cnnsvo/eval/plot_file.hpp"

#include <cmath>
#include <opencv2/imgcodecs.hpp>

#include "cnnsvo/error.hpp"

namespace cnnsvo::eval {

double niceTickStep(double range, int ticks) {
  const double raw = range / double(ticks);
  const double power = std::pow(10.0, std::floor(std::log10(raw)));
  for (double m : {1.0, 2.0, 5.0})
    if (m * power >= raw) return m * power;
  return 10.0 * power;
}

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
