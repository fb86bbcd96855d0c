#include "cnnsvo/synth/image_formation.hpp"

#include <cmath>
#include <opencv2/imgproc.hpp>
#include <random>
#include <sstream>

#include "cnnsvo/error.hpp"

namespace cnnsvo::synth {

namespace {
std::vector<std::string> split(const std::string& s, char sep) {
  std::vector<std::string> parts;
  std::string part;
  std::istringstream in(s);
  while (std::getline(in, part, sep)) parts.push_back(part);
  if (!s.empty() && s.back() == sep) parts.emplace_back();
  return parts;
}

bool parseInt(const std::string& s, int& out) {
  if (s.empty() || s.size() > 9 || s.find_first_not_of("0123456789") != std::string::npos)
    return false;
  out = std::stoi(s);
  return true;
}

bool parseNumber(const std::string& s, double& out) {
  if (s.empty()) return false;
  std::istringstream in(s);
  in >> out;
  return !in.fail() && in.eof() && std::isfinite(out);
}

const char* kSpecHelp =
    "KIND:FIRST-LAST[:PARAM] with KIND blank (value=0..255), gain (gain=G > 0), gamma (G > 0) or "
    "overexpose (gain=G > 0, default 4), e.g. "
    "blank:100-110,overexpose:150-170:gain=4,gamma:60-70:0.5";

ExposureFault parseItem(const std::string& item) {
  const auto bad = [&](const std::string& what) {
    return InputError("--faults", item, what + "; " + kSpecHelp);
  };
  const std::vector<std::string> parts = split(item, ':');
  if (parts.size() < 2 || parts.size() > 3) throw bad("KIND:RANGE[:PARAM]");
  ExposureFault f;
  std::string key;
  if (parts[0] == "blank")
    f.kind = FaultKind::Blank, f.value = 0, key = "value";
  else if (parts[0] == "gain")
    f.kind = FaultKind::Gain, key = "gain";
  else if (parts[0] == "gamma")
    f.kind = FaultKind::Gamma, key = "gamma";
  else if (parts[0] == "overexpose")
    f.kind = FaultKind::Overexpose, f.value = 4, key = "gain";
  else
    throw bad("a fault kind");
  const std::vector<std::string> range = split(parts[1], '-');
  if (range.size() == 1 && parseInt(range[0], f.first)) {
    f.last = f.first;
  } else if (range.size() != 2 || !parseInt(range[0], f.first) || !parseInt(range[1], f.last) ||
             f.first > f.last) {
    throw bad("a frame range FIRST-LAST of 0-based frame numbers with FIRST <= LAST");
  }
  if (parts.size() == 3) {
    std::string number = parts[2];
    if (const size_t eq = number.find('='); eq != std::string::npos) {
      if (number.substr(0, eq) != key) throw bad("parameter '" + key + "=' for " + parts[0]);
      number = number.substr(eq + 1);
    }
    if (!parseNumber(number, f.value)) throw bad("a finite number as " + key);
  } else if (f.kind == FaultKind::Gain || f.kind == FaultKind::Gamma) {
    throw bad("a " + key + " parameter");
  }
  if (f.kind == FaultKind::Blank && !(f.value >= 0 && f.value <= 255))
    throw bad("a blank value in 0..255");
  if (f.kind != FaultKind::Blank && !(f.value > 0)) throw bad("a positive " + key);
  return f;
}

// Gaussian by Box-Muller from mt19937 words: the same numbers with every standard library.
class GaussianSource {
 public:
  explicit GaussianSource(std::uint32_t seed) : rng_(seed) {}
  float next() {
    if (has_spare_) {
      has_spare_ = false;
      return spare_;
    }
    const double u1 = (double(rng_()) + 1.0) / 4294967297.0, u2 = double(rng_()) / 4294967296.0;
    const double r = std::sqrt(-2.0 * std::log(u1));
    spare_ = float(r * std::sin(2 * M_PI * u2));
    has_spare_ = true;
    return float(r * std::cos(2 * M_PI * u2));
  }

 private:
  std::mt19937 rng_;
  float spare_ = 0;
  bool has_spare_ = false;
};
}  // namespace

std::string faultKindName(FaultKind kind) {
  switch (kind) {
    case FaultKind::Blank:
      return "blank";
    case FaultKind::Gain:
      return "gain";
    case FaultKind::Gamma:
      return "gamma";
    case FaultKind::Overexpose:
      return "overexpose";
  }
  return "?";
}

std::vector<ExposureFault> parseFaultSpec(const std::string& spec) {
  std::vector<ExposureFault> faults;
  if (spec.empty()) return faults;
  for (const std::string& item : split(spec, ',')) faults.push_back(parseItem(item));
  return faults;
}

cv::Mat formImage(const cv::Mat& radiance, const geometry::PinholeCamera& camera, int frame,
                  std::uint32_t seed, const ImageFormationOptions& o) {
  CV_Assert(radiance.type() == CV_32FC1);
  cv::Mat blurred = radiance;
  if (o.blur_sigma_px > 0)
    cv::GaussianBlur(radiance, blurred, cv::Size(), o.blur_sigma_px, o.blur_sigma_px,
                     cv::BORDER_REPLICATE);
  std::vector<const ExposureFault*> active;
  for (const ExposureFault& f : o.faults)
    if (f.covers(frame)) active.push_back(&f);
  // Per-frame noise stream: frames are independent and any one can be re-rendered alone.
  GaussianSource noise(seed * 2654435761u ^ (std::uint32_t(frame) + 0x5bd1e995u));
  cv::Mat image(radiance.size(), CV_8UC1);
  for (int y = 0; y < radiance.rows; ++y) {
    const float* in = blurred.ptr<float>(y);
    uchar* out = image.ptr<uchar>(y);
    const double dy = (y - camera.cy()) / camera.fy();
    for (int x = 0; x < radiance.cols; ++x) {
      const double dx = (x - camera.cx()) / camera.fx();
      const double cos2 = 1.0 / (1.0 + dx * dx + dy * dy);
      double v = in[x] * (1.0 - o.vignetting * (1.0 - cos2 * cos2));
      bool blank = false;
      double blank_value = 0;
      for (const ExposureFault* f : active) {
        switch (f->kind) {
          case FaultKind::Gain:
            v = std::min(v * f->value, 255.0);
            break;
          case FaultKind::Overexpose:
            v = std::min(v * f->value, 255.0);
            break;
          case FaultKind::Gamma:
            v = 255.0 * std::pow(std::clamp(v, 0.0, 255.0) / 255.0, f->value);
            break;
          case FaultKind::Blank:
            blank = true, blank_value = f->value;
            break;
        }
      }
      if (blank) {  // a dead frame: exactly the level, no noise
        out[x] = cv::saturate_cast<uchar>(blank_value);
        continue;
      }
      if (o.noise_sigma > 0) v += o.noise_sigma * noise.next();
      out[x] = cv::saturate_cast<uchar>(v);
    }
  }
  return image;
}

}  // namespace cnnsvo::synth
