#pragma once
// From rendered radiance to the 8-bit image a camera would deliver: a mild optical blur,
// vignetting, exposure faults
// on chosen frame ranges (gain, gamma, over-exposure with clipping, blank frames) and Gaussian
// sensor noise seeded per frame.
#include <cstdint>
#include <opencv2/core.hpp>
#include <string>
#include <vector>

#include "cnnsvo/geometry/pinhole_camera.hpp"

namespace cnnsvo::synth {

enum class FaultKind { Blank, Gain, Gamma, Overexpose };

// Frames [first, last] (inclusive). value: blank level (0..255), gain factor, or gamma exponent.
struct ExposureFault {
  FaultKind kind = FaultKind::Blank;
  int first = 0, last = 0;
  double value = 0;
  bool covers(int frame) const { return frame >= first && frame <= last; }
};

// SPEC: comma list of KIND:FIRST-LAST[:PARAM] (or KIND:FRAME[:PARAM]), PARAM a number or
// key=number:
//   blank:100-110[:value=0]      every pixel = value (default 0)
//   gain:20-30:gain=0.5          radiance * gain, clipped to 0..255
//   gamma:60-70:0.5              255 * (radiance / 255)^gamma
//   overexpose:150-170[:gain=4]  radiance * gain (default 4), clipped at 255 (sensor saturation)
// Throws InputError naming the bad item on anything else. An empty SPEC gives no faults.
std::vector<ExposureFault> parseFaultSpec(const std::string& spec);
std::string faultKindName(FaultKind kind);

struct ImageFormationOptions {
  // Optics: Gaussian point spread [px] applied to the radiance first (the lens and the pixel's
  // own area beyond the renderer's box filter); 0 = none.
  double blur_sigma_px = 0.5;
  double noise_sigma = 2.0;  // grey levels, Gaussian, per pixel; 0 = none
  double vignetting = 0.3;   // brightness at angle a: 1 - vignetting * (1 - cos^4 a)
  std::vector<ExposureFault> faults;
};

// Applies the above in the order a camera does (optics, exposure, read noise, quantisation);
// faults apply in the order listed. Deterministic for (seed, frame).
cv::Mat formImage(const cv::Mat& radiance, const geometry::PinholeCamera& camera, int frame,
                  std::uint32_t seed, const ImageFormationOptions& options);

}  // namespace cnnsvo::synth
