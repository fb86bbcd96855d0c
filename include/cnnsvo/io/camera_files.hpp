#pragma once
// Camera calibration files: rpg_svo YAML (cam_width ... cam_d0..cam_d3 [cam_d4]) and the
// KITTI odometry calib.txt projection matrices.
#include <string>

#include "cnnsvo/geometry/pinhole_camera.hpp"

namespace cnnsvo::io {

// YAML keys: cam_width, cam_height, cam_fx, cam_fy, cam_cx, cam_cy, cam_d0..cam_d3 = k1 k2 p1 p2,
// optional cam_d4 = k3; cam_model, if present, must be Pinhole. Throws InputError naming the key.
geometry::PinholeCamera loadCameraYaml(const std::string& path);

// KITTI calib.txt: line "P<camera_index>: 12 numbers" (3x4, row-major) gives fx = P00, fy = P11,
// cx = P02, cy = P12. The image carries no size, so the caller passes the image size; the width is
// cut down to a multiple of 16 (1241 -> 1232, 1226 -> 1216), as the original's camera files do.
geometry::PinholeCamera loadKittiCalib(const std::string& path, int camera_index, int image_width,
                                       int image_height);

}  // namespace cnnsvo::io
