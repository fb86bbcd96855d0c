#pragma once
// The feature detector as the VO parameters configure it (grid cell, pyramid levels, FAST and
// Shi-Tomasi thresholds), shared by every place that detects new features.
#include "cnnsvo/config/vo_parameters.hpp"
#include "cnnsvo/image/feature_detection.hpp"

namespace cnnsvo::tracking {

image::DetectorOptions detectorOptions(const config::VoParameters& p, int max_features);

}  // namespace cnnsvo::tracking
