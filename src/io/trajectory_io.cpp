#include "cnnsvo/io/trajectory_io.hpp"

#include <charconv>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <iomanip>
#include <string>

#include "cnnsvo/error.hpp"
#include "cnnsvo/io/text_table.hpp"

namespace cnnsvo::io {

namespace {
using geometry::SE3;
using geometry::SO3;
using geometry::Vec3;

std::string at(const TextTable& t, const TextRow& r) { return t.path + ":" + std::to_string(r.line); }

bool isIntegerToken(const std::string& token) {
  if (token.empty()) return false;
  size_t start = (token[0] == '-' || token[0] == '+') ? 1 : 0;
  if (start == token.size()) return false;
  for (size_t i = start; i < token.size(); ++i)
    if (token[i] < '0' || token[i] > '9') return false;
  return true;
}

// Beyond 1e100 m the alignment's sums of squares and products overflow, and it then called the
// trajectory collinear without naming the line (a broken 1e300); any diverged estimate of a
// real run is far inside.
Vec3 requirePosition(const TextTable& t, const TextRow& r, const Vec3& p) {
  if (!(p.cwiseAbs().maxCoeff() <= 1e100))
    throw InputError(at(t, r), "position", "coordinates within 1e100 m");
  return p;
}

SE3 poseFromRowMajor(const TextTable& t, const TextRow& r, size_t first) {
  Eigen::Matrix<double, 3, 4> Rt;
  for (int i = 0; i < 3; ++i)
    for (int j = 0; j < 4; ++j) Rt(i, j) = r.values[first + 4 * i + j];
  requirePosition(t, r, Rt.col(3));
  try {
    return SE3::fromMatrix(Rt);
  } catch (const std::invalid_argument& e) {
    throw InputError(at(t, r), "rotation", e.what());
  }
}

SE3 poseFromQuaternion(const TextTable& t, const TextRow& r, const Vec3& p, double qw,
                       double qx, double qy, double qz) {
  const double norm = std::sqrt(qw * qw + qx * qx + qy * qy + qz * qz);
  if (std::abs(norm - 1.0) > 1e-2)
    throw InputError(at(t, r), "quaternion", "unit length, found norm " + std::to_string(norm));
  return SE3(SO3(Eigen::Quaterniond(qw, qx, qy, qz)), requirePosition(t, r, p));
}

// A pose's time: one going back (two runs pasted together, a sort gone wrong) would pair poses
// with the wrong reference without a word; one repeated is counted.
void addTime(Trajectory& traj, double time, const std::string& where) {
  if (!traj.times.empty()) {
    if (time < traj.times.back()) {
      char text[96];  // nanoseconds: EuRoC's stamps differ below std::to_string's 6 decimals
      std::snprintf(text, sizeof text, "times that do not go back, found %.9f after %.9f", time, traj.times.back());
      throw InputError(where, "timestamp", text);
    }
    traj.repeated_times += time == traj.times.back();
  }
  traj.times.push_back(time);
}

bool hasEurocHeader(const std::string& path) {
  std::ifstream in(path);
  std::string first;
  readTextLine(in, first, path);
  return first.rfind("#timestamp", 0) == 0 && first.find("p_RS_R_x") != std::string::npos;
}

Trajectory readEuroc(const std::string& path) {
  // The header starts with '#', so the table reader skips it as a comment.
  const TextTable t = readTextTable(path);
  Trajectory traj;
  traj.source = path;
  for (const auto& r : t.rows) {
    // 8, or EuRoC's state ground truth with velocity and biases after the pose: another count
    // is another format (a KITTI file's 12 numbers read as stamps broke the time order first).
    if (r.values.size() != 8 && r.values.size() != 17)
      throw InputError(at(t, r), "columns", "8 (timestamp, p xyz, q wxyz) or 17 (with EuRoC's velocity and biases), found " +
                                                std::to_string(r.values.size()));
    const Vec3 p(r.values[1], r.values[2], r.values[3]);
    addTime(traj, r.values[0] * 1e-9, at(t, r));  // EuRoC stamps are nanoseconds
    traj.poses.push_back(poseFromQuaternion(t, r, p, r.values[4], r.values[5], r.values[6],
                                            r.values[7]));
  }
  return traj;
}
}  // namespace

TrajectoryFormat parseTrajectoryFormat(const std::string& name) {
  if (name == "kitti") return TrajectoryFormat::Kitti;
  if (name == "kitti-index") return TrajectoryFormat::KittiIndex;
  if (name == "kitti-time") return TrajectoryFormat::KittiTime;
  if (name == "tum") return TrajectoryFormat::Tum;
  if (name == "euroc") return TrajectoryFormat::Euroc;
  throw InputError("trajectory format", name, "one of kitti, kitti-index, kitti-time, tum, euroc");
}

std::string formatName(TrajectoryFormat f) {
  switch (f) {
    case TrajectoryFormat::Kitti: return "kitti";
    case TrajectoryFormat::KittiIndex: return "kitti-index";
    case TrajectoryFormat::KittiTime: return "kitti-time";
    case TrajectoryFormat::Tum: return "tum";
    case TrajectoryFormat::Euroc: return "euroc";
  }
  return "?";
}

namespace {
// A time as the shortest text that reads back as the same double (0.4, not 0.40000000000000002);
// with `point`, always with a decimal point or exponent (a KITTI-time file's 0 must read back
// as a time, not a matrix entry).
std::string exactTime(double t, bool point) {
  char buf[64];
  const auto end = std::to_chars(buf, buf + sizeof buf, t == 0 ? 0.0 : t).ptr;
  std::string text(buf, end);
  if (point && text.find_first_of(".eEn") == std::string::npos) text += ".0";
  return text;
}

// -0 prints as "-0": a rotation entry of exactly zero is written as 0.
double unsignedZero(double v) { return v == 0 ? 0.0 : v; }

// A whole number of at least 1e12 is no time in seconds (31 700 years) but EuRoC's nanoseconds
// (1.4e18 in its recordings): a headerless EuRoC file, whose quaternion is w first, must not
// pass for TUM's x y z w.
bool hasNanosecondStamp(const TextRow& row) {
  return isIntegerToken(row.tokens[0]) && row.values[0] >= 1e12;
}

// EuRoC is CSV; TUM separates by spaces (a TUM file with whole-number stamps stays TUM).
bool firstDataLineIsCsv(const std::string& path) {
  std::ifstream in(path);
  std::string line;
  while (readTextLine(in, line, path)) {
    const size_t start = line.find_first_not_of(" \t\r");
    if (start == std::string::npos || line[start] == '#') continue;
    return line.find(',') != std::string::npos;
  }
  return false;
}
}  // namespace

TrajectoryFormat detectTrajectoryFormat(const std::string& path) {
  if (hasEurocHeader(path)) return TrajectoryFormat::Euroc;
  const TextTable t = readTextTable(path);
  const TextRow& first = t.rows.front();
  const size_t n = first.values.size();
  if ((n == 8 || n == 17) && hasNanosecondStamp(first) && firstDataLineIsCsv(path)) return TrajectoryFormat::Euroc;
  switch (n) {
    case 12: return TrajectoryFormat::Kitti;
    case 13: {
      for (const auto& r : t.rows)
        if (!isIntegerToken(r.tokens[0])) return TrajectoryFormat::KittiTime;
      return TrajectoryFormat::KittiIndex;
    }
    case 8: return TrajectoryFormat::Tum;
    default:
      throw InputError(at(t, first), "columns",
                       "12 (kitti), 13 (kitti-index / kitti-time), 8 (tum, or euroc: CSV with a "
                       "nanosecond stamp) or 17 (euroc state, the same) numbers, found " +
                           std::to_string(first.values.size()) +
                           (n == 17 ? " without a nanosecond stamp in CSV" : ""));
  }
}

Trajectory readTrajectory(const std::string& path, std::optional<TrajectoryFormat> format) {
  const TrajectoryFormat f = format ? *format : detectTrajectoryFormat(path);
  if (f == TrajectoryFormat::Euroc) return readEuroc(path);
  const TextTable t = readTextTable(path);
  Trajectory traj;
  traj.source = path;
  traj.poses.reserve(t.rows.size());
  switch (f) {
    case TrajectoryFormat::Kitti:
      requireColumns(t, 12, "KITTI pose");
      for (size_t i = 0; i < t.rows.size(); ++i) {
        traj.poses.push_back(poseFromRowMajor(t, t.rows[i], 0));
        traj.frame_indices.push_back(static_cast<long>(i));
      }
      break;
    case TrajectoryFormat::KittiIndex:
    case TrajectoryFormat::KittiTime:
      requireColumns(t, 13, "KITTI pose with leading " +
                                std::string(f == TrajectoryFormat::KittiIndex ? "index" : "time"));
      for (const auto& r : t.rows) {
        if (f == TrajectoryFormat::KittiIndex) {
          if (!isIntegerToken(r.tokens[0]) || r.values[0] < 0)
            throw InputError(at(t, r), "column 1", "a non-negative integer frame index, found '" +
                                                       r.tokens[0] + "'");
          if (!traj.frame_indices.empty() && r.values[0] <= traj.frame_indices.back())
            throw InputError(at(t, r), "column 1", "increasing frame indices");
          traj.frame_indices.push_back(static_cast<long>(r.values[0]));
        } else {
          addTime(traj, r.values[0], at(t, r));
        }
        traj.poses.push_back(poseFromRowMajor(t, r, 1));
      }
      break;
    case TrajectoryFormat::Tum:
      requireColumns(t, 8, "TUM pose (t tx ty tz qx qy qz qw)");
      for (const auto& r : t.rows) {
        const auto& v = r.values;
        addTime(traj, v[0], at(t, r));
        traj.poses.push_back(poseFromQuaternion(t, r, Vec3(v[1], v[2], v[3]), v[7], v[4], v[5], v[6]));
      }
      break;
    case TrajectoryFormat::Euroc: break;  // handled above
  }
  return traj;
}

void attachTimes(Trajectory& trajectory, const std::string& times_path) {
  // Replacing a file's own times would silently re-pair it (a TUM file given a KITTI times file).
  if (trajectory.hasTimes())
    throw InputError(times_path, "times file",
                     "none for " + trajectory.source + ", which has its own times (a times file is for poses without "
                     "times: kitti, kitti-index)");
  std::vector<double> times = readTimes(times_path);
  if (times.size() < trajectory.size())
    throw InputError(times_path, "line count",
                     "at least " + std::to_string(trajectory.size()) + " times (one per pose of " +
                         trajectory.source + "), found " + std::to_string(times.size()));
  // Plain KITTI: pose i is frame i. Indexed KITTI: pose k is frame frame_indices[k].
  std::vector<double> attached;
  attached.reserve(trajectory.size());
  for (size_t k = 0; k < trajectory.size(); ++k) {
    const long frame = trajectory.hasFrameIndices() ? trajectory.frame_indices[k] : long(k);
    if (frame >= static_cast<long>(times.size()))
      throw InputError(times_path, "line count",
                       "a time for frame " + std::to_string(frame) + " of " + trajectory.source);
    attached.push_back(times[frame]);
  }
  trajectory.times = std::move(attached);
}

void writeTrajectory(const std::string& path, const Trajectory& traj, TrajectoryFormat f) {
  const bool needs_times = f == TrajectoryFormat::KittiTime || f == TrajectoryFormat::Tum ||
                           f == TrajectoryFormat::Euroc;
  if (needs_times && traj.times.size() != traj.size())
    throw InputError(path, "timestamps", "one time per pose for format " + formatName(f));
  if (f == TrajectoryFormat::KittiIndex && traj.frame_indices.size() != traj.size())
    throw InputError(path, "frame indices", "one frame index per pose for format kitti-index");
  std::ofstream out(path);
  if (!out) throw InputError(path, "", "a writable file");
  out << std::setprecision(9);
  if (f == TrajectoryFormat::Euroc)
    out << "#timestamp [ns],p_RS_R_x [m],p_RS_R_y [m],p_RS_R_z [m],q_RS_w [],q_RS_x [],q_RS_y [],"
           "q_RS_z []\n";
  for (size_t i = 0; i < traj.size(); ++i) {
    const SE3& T = traj.poses[i];
    const Vec3& p = T.translation();
    if (f == TrajectoryFormat::Tum || f == TrajectoryFormat::Euroc) {
      const Eigen::Quaterniond q = T.rotation().quaternion();
      if (f == TrajectoryFormat::Tum) {
        out << exactTime(traj.times[i], false) << ' ' << unsignedZero(p.x()) << ' ' << unsignedZero(p.y())
            << ' ' << unsignedZero(p.z()) << ' ' << unsignedZero(q.x()) << ' ' << unsignedZero(q.y()) << ' '
            << unsignedZero(q.z()) << ' ' << unsignedZero(q.w()) << '\n';
      } else {
        out << static_cast<long long>(std::llround(traj.times[i] * 1e9)) << ',' << unsignedZero(p.x()) << ','
            << unsignedZero(p.y()) << ',' << unsignedZero(p.z()) << ',' << unsignedZero(q.w()) << ','
            << unsignedZero(q.x()) << ',' << unsignedZero(q.y()) << ',' << unsignedZero(q.z()) << '\n';
      }
      continue;
    }
    if (f == TrajectoryFormat::KittiIndex) out << traj.frame_indices[i] << ' ';
    if (f == TrajectoryFormat::KittiTime)
      out << exactTime(traj.times[i], true) << ' ';
    const auto Rt = T.matrix3x4();
    for (int r = 0; r < 3; ++r)
      for (int c = 0; c < 4; ++c) out << unsignedZero(Rt(r, c)) << ((r == 2 && c == 3) ? '\n' : ' ');
  }
  out.close();  // the last buffer is written here: a full disk fails now, not silently later
  if (!out) throw InputError(path, "", "a writable file (write failed; is the disk full?)");
}

}  // namespace cnnsvo::io
