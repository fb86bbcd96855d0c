#pragma once
// Shared check of the depth maps the pipeline hands to the gt, files and simulated backends.
#include <string>

#include "cnnsvo/depth/depth_predictor.hpp"

namespace cnnsvo::depth::detail {

// `depth` must be a CV_32FC1 map of the camera size; InputError naming the frame and `where`
// the map should have come from otherwise (missing: named by `file`, the file it was looked
// for in, where one is known; else by the frame's image).
const cv::Mat& requireDepth(const cv::Mat& depth, const geometry::PinholeCamera& camera,
                            const FrameContext& frame, const std::string& what,
                            const std::string& where, const std::string& file = "");

}  // namespace cnnsvo::depth::detail
