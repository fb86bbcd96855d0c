#pragma once
// Ray casting of a StreetScene through an undistorted pinhole camera: band-limited radiance for
// the image (supersampled coverage, prefiltered textures) and the exact z-depth of each
// pixel-centre ray for the ground truth.
#include <opencv2/core.hpp>

#include "cnnsvo/geometry/pinhole_camera.hpp"
#include "cnnsvo/synth/street_scene.hpp"

namespace cnnsvo::synth {

struct RenderOptions {
  // n x n rays per pixel on a regular grid: the share of each surface (and the sky) in the
  // pixel, i.e. anti-aliased silhouettes. Textures need no rays of their own: each surface in
  // the pixel is shaded once, its texture box-filtered over the pixel's footprint.
  int supersampling = 2;
  double max_range_m = 80.0;  // surfaces entirely farther than this are culled (read as sky)
  double near_m = 0.05;       // hits closer than this are ignored
  // Texture prefilter: each ray's texture lookup is box-filtered over the surface footprint of
  // this many pixels (see synth/texture.hpp), so the image is band-limited like a camera's
  // integration over its pixel and the same in every frame; 0 = point sampling (aliased).
  double texture_filter_px = 1.0;
};

struct RenderedView {
  cv::Mat radiance;  // CV_32FC1, grey levels before exposure (nominally 0..255)
  cv::Mat depth;     // CV_32FC1 z-depth [m] of the pixel-centre ray, +inf where it sees sky
};

// Pixel (u, v) has its centre at (u, v) in the camera's pixel coordinates. The camera must have
// no distortion (the ground truth is for the ideal pinhole); throws InputError otherwise.
RenderedView renderView(const StreetScene& scene, const geometry::PinholeCamera& camera,
                        const geometry::SE3& T_world_cam, const RenderOptions& options = {});

}  // namespace cnnsvo::synth
