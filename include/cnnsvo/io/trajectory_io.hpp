#pragma once
// Trajectory files: KITTI (12 numbers: row-major 3x4 T_world_cam), KITTI with a leading frame
// index (kitti-odom-eval) or timestamp (RobotCar ground truth), TUM (t tx ty tz qx qy qz qw)
// and the EuRoC ground-truth CSV (#timestamp [ns], p_RS_R_x.., q_RS_w, q_RS_x.., ...).
#include <optional>
#include <string>
#include <vector>

#include "cnnsvo/geometry/se3.hpp"

namespace cnnsvo::io {

enum class TrajectoryFormat { Kitti, KittiIndex, KittiTime, Tum, Euroc };

// "kitti", "kitti-index", "kitti-time", "tum", "euroc"; throws InputError on other names.
TrajectoryFormat parseTrajectoryFormat(const std::string& name);
std::string formatName(TrajectoryFormat format);

struct Trajectory {
  std::vector<geometry::SE3> poses;  // T_world_cam
  std::vector<double> times;         // seconds; empty when the file has none
  std::vector<long> frame_indices;   // frame numbers; for plain KITTI the 0-based line order
  std::string source;                // file it came from, for messages
  // Poses whose time equals the one before (a motion-capture ground truth rounded to 0.1 ms has
  // a few; see cnnsvo-eval for how they pair). A time that goes back is an error when read.
  int repeated_times = 0;

  size_t size() const { return poses.size(); }
  bool hasTimes() const { return !times.empty(); }
  bool hasFrameIndices() const { return !frame_indices.empty(); }
};

// From the columns of the first data line: 12 = kitti; 13 with an all-integer first column =
// kitti-index, else kitti-time; 8 = tum; a '#timestamp' CSV header with p_RS_R_x = euroc.
TrajectoryFormat detectTrajectoryFormat(const std::string& path);

// Reads a trajectory; the format is detected when not given. Malformed lines, wrong column
// counts, NaN and non-rotation matrices throw InputError with file:line.
Trajectory readTrajectory(const std::string& path,
                          std::optional<TrajectoryFormat> format = std::nullopt);

// Writes in the given format (times/indices required where the format has them; plain KITTI
// writes poses only). Throws InputError if the file cannot be written.
void writeTrajectory(const std::string& path, const Trajectory& trajectory,
                     TrajectoryFormat format);

// Attaches a one-column times file (KITTI times.txt) to a trajectory without times: plain KITTI
// pose i takes line i (so a file of the first frames of a sequence, a run that stopped early,
// takes the first times), kitti-index pose k the line of its frame index. InputError when a
// pose has no line. A plain KITTI file of some frames only (keyframes) cannot be stamped this
// way: it says nothing of which frames; such files carry their times (kitti-time, TUM). A
// trajectory that has times already is refused (InputError naming the times file).
void attachTimes(Trajectory& trajectory, const std::string& times_path);

}  // namespace cnnsvo::io
