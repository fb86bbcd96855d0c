#pragma once
// Top view of an aligned estimate against its reference, as a PNG with axes in metres.
#include <string>
#include <vector>

#include "cnnsvo/geometry/so3.hpp"

namespace cnnsvo::eval {

struct PlotSeries {
  std::string label;
  std::vector<geometry::Vec3> positions;
  int b = 0, g = 0, r = 0;  // line colour (OpenCV BGR)
  bool crosses = false;     // an X at each position instead of a line (e.g. frames where tracking was lost)
};

// Projects onto the plane of the two axes along which the first series spreads most (x-z for
// a forward-looking KITTI camera, x-y for TUM's z-up world), draws a metric grid with labelled
// ticks and a legend; a dot marks where each line starts. Throws InputError if the file cannot
// be written.
void plotTopView(const std::string& path, const std::vector<PlotSeries>& series,
                 const std::string& title);

}  // namespace cnnsvo::eval
