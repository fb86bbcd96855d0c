#pragma once
// Shared check of the depth maps the pipeline hands to the gt, files and simulated backends.
#include <string>

#include "cnnsvo/depth/depth_predictor.hpp"

namespace cnnsvo::depth::detail {

// `depth` must be a CV_32FC1 map of the camera size; InputError naming the frame and `where`
// the map should have come from otherwise.
const cv::Mat& requireDepth(const cv::Mat& depth, const geometry::PinholeCamera& camera,
                            const FrameContext& frame, const std::string& what,
                            const std::string& where);

}  // namespace cnnsvo::depth::detail
