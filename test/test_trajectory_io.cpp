// Trajectory files (KITTI, KITTI with index or time, TUM, EuRoC), text tables and camera files:
// write/read round trips, format detection, the real reference files in CNNSVO_DATA_DIR, and
// bad input that must fail with an InputError naming the file (and line).
#include <gtest/gtest.h>

#include "temp_dir.hpp"

#include <chrono>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <functional>
#include <numbers>
#include <optional>
#include <random>
#include <sstream>
#include <string>
#include <vector>

#include "cnnsvo/error.hpp"
#include "cnnsvo/geometry/se3.hpp"
#include "cnnsvo/io/camera_files.hpp"
#include "cnnsvo/io/text_table.hpp"
#include "cnnsvo/io/trajectory_io.hpp"
#include "input_error.hpp"

namespace {

namespace fs = std::filesystem;
using cnnsvo::InputError;
using cnnsvo::geometry::SE3;
using cnnsvo::geometry::SO3;
using cnnsvo::geometry::Vec3;
using cnnsvo::geometry::Vec6;
using cnnsvo::io::Trajectory;
using cnnsvo::io::TrajectoryFormat;

using cnnsvo::test::TempDir;

class TrajectoryIoTest : public ::testing::Test {
 protected:
  TempDir tmp;
};

using cnnsvo::test::inputErrorOf;

#define EXPECT_CONTAINS(haystack, needle)                          \
  EXPECT_NE(std::string(haystack).find(needle), std::string::npos) \
      << "message '" << (haystack) << "' does not contain '" << (needle) << "'"

const std::string kIdentity12 = "1 0 0 0 0 1 0 0 0 0 1 0";

Trajectory randomTrajectory(size_t n, unsigned seed) {
  std::mt19937 gen(seed);
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  Trajectory t;
  double time = 1403636579.0 + 0.123456;  // EuRoC-like epoch seconds
  long index = 3;
  for (size_t i = 0; i < n; ++i) {
    Vec6 xi;
    xi << 100 * u(gen), 100 * u(gen), 10 * u(gen), 3 * u(gen), 3 * u(gen), 3 * u(gen);
    // Rotation vector of norm < pi keeps exp well away from the pi singularity, but the
    // random rotation set covers all quaternion sign cases.
    if (xi.tail<3>().norm() >= std::numbers::pi) xi.tail<3>() *= 3.0 / xi.tail<3>().norm();
    t.poses.push_back(SE3::exp(xi));
    time += 0.05 + 0.01 * (u(gen) + 1.0);
    t.times.push_back(time);
    index += 1 + static_cast<long>(3 * (u(gen) + 1.0));
    t.frame_indices.push_back(index);
  }
  // A pose with a rotation of exactly pi (quaternion w = 0) and the identity.
  t.poses[1] = SE3(SO3::fromMatrix(Eigen::Vector3d(-1, 1, -1).asDiagonal()), Vec3(0.5, 2, -3));
  t.poses[2] = SE3();
  return t;
}

void expectPosesNear(const Trajectory& got, const Trajectory& want, double rel) {
  ASSERT_EQ(got.size(), want.size());
  for (size_t i = 0; i < want.size(); ++i) {
    const auto& a = got.poses[i];
    const auto& b = want.poses[i];
    EXPECT_LT((a.rotation().matrix() - b.rotation().matrix()).cwiseAbs().maxCoeff(), rel)
        << "pose " << i;
    EXPECT_LT((a.translation() - b.translation()).norm(),
              rel * std::max(1.0, b.translation().norm()))
        << "pose " << i << ": " << a.translation().transpose() << " vs "
        << b.translation().transpose();
  }
}

// ---------------------------------------------------------------------------------------------
// Round trips

TEST_F(TrajectoryIoTest, RoundTripEveryFormat) {
  const Trajectory original = randomTrajectory(50, 7);
  for (TrajectoryFormat f :
       {TrajectoryFormat::Kitti, TrajectoryFormat::KittiIndex, TrajectoryFormat::KittiTime,
        TrajectoryFormat::Tum, TrajectoryFormat::Euroc}) {
    SCOPED_TRACE(cnnsvo::io::formatName(f));
    const std::string path = tmp.file("traj_" + cnnsvo::io::formatName(f) + ".txt");
    cnnsvo::io::writeTrajectory(path, original, f);
    EXPECT_EQ(cnnsvo::io::detectTrajectoryFormat(path), f);

    for (const bool detect : {true, false}) {
      const Trajectory back =
          detect ? cnnsvo::io::readTrajectory(path) : cnnsvo::io::readTrajectory(path, f);
      EXPECT_EQ(back.source, path);
      expectPosesNear(back, original, 1e-8);
      switch (f) {
        case TrajectoryFormat::Kitti:
          EXPECT_FALSE(back.hasTimes());
          ASSERT_EQ(back.frame_indices.size(), original.size());
          for (size_t i = 0; i < back.size(); ++i) EXPECT_EQ(back.frame_indices[i], long(i));
          break;
        case TrajectoryFormat::KittiIndex:
          EXPECT_FALSE(back.hasTimes());
          EXPECT_EQ(back.frame_indices, original.frame_indices);
          break;
        case TrajectoryFormat::KittiTime:
        case TrajectoryFormat::Tum:
          ASSERT_EQ(back.times.size(), original.size());
          for (size_t i = 0; i < back.size(); ++i) EXPECT_EQ(back.times[i], original.times[i]);
          break;
        case TrajectoryFormat::Euroc:
          // Nanosecond integers; a double near 1.4e9 s carries ~0.2 us.
          ASSERT_EQ(back.times.size(), original.size());
          for (size_t i = 0; i < back.size(); ++i)
            EXPECT_NEAR(back.times[i], original.times[i], 1e-6);
          break;
      }
    }
  }
}

TEST_F(TrajectoryIoTest, KittiTimeWithWholeSecondTimesIsStillDetectedAsKittiTime) {
  // Times that happen to be whole seconds (1 Hz logs, or a relative time that starts at 0 on
  // every line) must not turn a written kitti-time file into kitti-index on reading.
  Trajectory t;
  for (int i = 0; i < 4; ++i) {
    t.poses.push_back(SE3(SO3(), Vec3(i, 0, 0)));
    t.times.push_back(i);
  }
  const std::string path = tmp.file("whole_seconds.txt");
  cnnsvo::io::writeTrajectory(path, t, TrajectoryFormat::KittiTime);
  EXPECT_EQ(cnnsvo::io::detectTrajectoryFormat(path), TrajectoryFormat::KittiTime);
  const Trajectory back = cnnsvo::io::readTrajectory(path);
  EXPECT_EQ(back.times, t.times);
}

TEST_F(TrajectoryIoTest, TimesAreWrittenAsTheirShortestExactTextAndZeroWithoutASign) {
  // 0.4 s reads 0.4 (not 0.40000000000000002, which is the same double), and a rotation entry of
  // -0 (from a 180-degree turn's product) is written as 0; both still read back exactly.
  Trajectory t;
  t.poses.push_back(SE3(SO3(), Vec3(-0.0, 1, 2)));
  t.poses.push_back(SE3(SO3::exp(Vec3(0, std::numbers::pi, 0)), Vec3(3, 0, 0)));
  t.times = {0.4, 4.0 / 3.0};
  for (const TrajectoryFormat f : {TrajectoryFormat::Tum, TrajectoryFormat::KittiTime}) {
    SCOPED_TRACE(cnnsvo::io::formatName(f));
    const std::string path = tmp.file("short_" + cnnsvo::io::formatName(f) + ".txt");
    cnnsvo::io::writeTrajectory(path, t, f);
    std::ifstream in(path);
    std::string first, second;
    std::getline(in, first);
    std::getline(in, second);
    EXPECT_EQ(first.rfind("0.4 ", 0), 0u) << first;
    EXPECT_EQ(second.rfind("1.3333333333333333 ", 0), 0u) << second;
    EXPECT_EQ((" " + first + " " + second + " ").find(" -0 "), std::string::npos) << first << "\n" << second;
    const Trajectory back = cnnsvo::io::readTrajectory(path);
    EXPECT_EQ(back.times, t.times);
    expectPosesNear(back, t, 1e-8);
  }
}

TEST_F(TrajectoryIoTest, DetectionByColumns) {
  // 13 columns: all-integer first column -> kitti-index; one real -> kitti-time.
  const std::string index =
      tmp.write("index.txt", "0 " + kIdentity12 + "\n5 " + kIdentity12 + "\n");
  EXPECT_EQ(cnnsvo::io::detectTrajectoryFormat(index), TrajectoryFormat::KittiIndex);
  const std::string time =
      tmp.write("time.txt", "0 " + kIdentity12 + "\n0.5 " + kIdentity12 + "\n");
  EXPECT_EQ(cnnsvo::io::detectTrajectoryFormat(time), TrajectoryFormat::KittiTime);
  const std::string time0 = tmp.write("time0.txt", "0.0 " + kIdentity12 + "\n");
  EXPECT_EQ(cnnsvo::io::detectTrajectoryFormat(time0), TrajectoryFormat::KittiTime);
  const std::string kitti = tmp.write("kitti.txt", "# comment\n\n" + kIdentity12 + "\n");
  EXPECT_EQ(cnnsvo::io::detectTrajectoryFormat(kitti), TrajectoryFormat::Kitti);
  const std::string tum = tmp.write("tum.txt", "# t x y z qx qy qz qw\n1.5 1 2 3 0 0 0 1\n");
  EXPECT_EQ(cnnsvo::io::detectTrajectoryFormat(tum), TrajectoryFormat::Tum);
  const std::string euroc = tmp.write(
      "euroc.csv",
      "#timestamp [ns],p_RS_R_x [m],p_RS_R_y [m],p_RS_R_z [m],q_RS_w [],q_RS_x [],q_RS_y [],"
      "q_RS_z []\n1403636579758555392,4.688,-1.786,0.783,0.534,-0.153,-0.827,-0.082\n");
  EXPECT_EQ(cnnsvo::io::detectTrajectoryFormat(euroc), TrajectoryFormat::Euroc);
  const Trajectory e = cnnsvo::io::readTrajectory(euroc);
  ASSERT_EQ(e.size(), 1u);
  EXPECT_NEAR(e.times[0], 1403636579.758555392, 1e-6);
  EXPECT_LT((e.poses[0].translation() - Vec3(4.688, -1.786, 0.783)).norm(), 1e-12);
  // EuRoC quaternions are w first.
  const Eigen::Quaterniond q = Eigen::Quaterniond(0.534, -0.153, -0.827, -0.082).normalized();
  EXPECT_LT((e.poses[0].rotation().matrix() - q.toRotationMatrix()).cwiseAbs().maxCoeff(), 1e-12);

  // EuRoC's state ground truth (17 columns) reads the pose; a KITTI file's 12 do not pass for it.
  const std::string state = tmp.write(
      "state.csv", "1403636579758555392,4.688,-1.786,0.783,0.534,-0.153,-0.827,-0.082,0,0,0,0,0,0,0,0,0\n");
  EXPECT_LT((cnnsvo::io::readTrajectory(state, TrajectoryFormat::Euroc).poses[0].translation() - Vec3(4.688, -1.786, 0.783)).norm(), 1e-12);
  // Without the header, EuRoC's nanosecond stamps tell it from TUM (seconds, quaternion x y z w).
  const std::string bare = tmp.write("bare.csv", "1403636579758555392,4.688,-1.786,0.783,0.534,-0.153,-0.827,-0.082\n");
  EXPECT_EQ(cnnsvo::io::detectTrajectoryFormat(bare), TrajectoryFormat::Euroc);
  const Trajectory b = cnnsvo::io::readTrajectory(bare);
  EXPECT_NEAR(b.times[0], 1403636579.758555392, 1e-6);
  EXPECT_LT((b.poses[0].rotation().matrix() - q.toRotationMatrix()).cwiseAbs().maxCoeff(), 1e-12);
  EXPECT_EQ(cnnsvo::io::detectTrajectoryFormat(state), TrajectoryFormat::Euroc);
  // TUM's stamps in seconds, whole or not, stay TUM; so do whole-number nanoseconds separated
  // by spaces (TUM's layout: x y z w).
  const std::string whole = tmp.write("whole.txt", "1403636579 1 2 3 0 0 0 1\n");
  EXPECT_EQ(cnnsvo::io::detectTrajectoryFormat(whole), TrajectoryFormat::Tum);
  const std::string ns_tum = tmp.write("ns_tum.txt", "# t x y z qx qy qz qw\n1403636579758555392 1 2 3 0 0 0 1\n");
  EXPECT_EQ(cnnsvo::io::detectTrajectoryFormat(ns_tum), TrajectoryFormat::Tum);
  const std::string twelve = tmp.write("twelve.txt", kIdentity12 + "\n" + kIdentity12 + "\n");
  EXPECT_CONTAINS(inputErrorOf([&] { cnnsvo::io::readTrajectory(twelve, TrajectoryFormat::Euroc); }),
                  twelve + ":1: columns: expected 8 (timestamp, p xyz, q wxyz) or 17");

  // A broken position (1e300) names its line, in both layouts.
  const std::string far_kitti = tmp.write("far.txt", kIdentity12 + "\n1 0 0 1e300 0 1 0 0 0 0 1 0\n");
  EXPECT_CONTAINS(inputErrorOf([&] { cnnsvo::io::readTrajectory(far_kitti); }),
                  far_kitti + ":2: position: expected coordinates within 1e100 m");
  const std::string far_tum = tmp.write("far_tum.txt", "1.0 0 0 0 0 0 0 1\n2.0 0 -2e101 0 0 0 0 1\n");
  EXPECT_CONTAINS(inputErrorOf([&] { cnnsvo::io::readTrajectory(far_tum); }), far_tum + ":2: position");
  const std::string seven = tmp.write("seven.txt", "1 2 3 4 5 6 7\n");
  const std::string msg = inputErrorOf([&] { cnnsvo::io::detectTrajectoryFormat(seven); });
  EXPECT_CONTAINS(msg, seven + ":1");
}

TEST_F(TrajectoryIoTest, TumQuaternionOrderIsXyzw) {
  // 90 deg about z: qz = qw = sqrt(1/2) maps x to y.
  const double h = std::sqrt(0.5);
  const std::string p = tmp.write(
      "tum_q.txt", "10.0 1 2 3 0 0 " + std::to_string(h) + " " + std::to_string(h) + "\n");
  const Trajectory t = cnnsvo::io::readTrajectory(p);
  ASSERT_EQ(t.size(), 1u);
  EXPECT_EQ(t.times[0], 10.0);
  EXPECT_LT((t.poses[0].rotation() * Vec3::UnitX() - Vec3::UnitY()).norm(), 1e-6);
  EXPECT_LT((t.poses[0].translation() - Vec3(1, 2, 3)).norm(), 1e-15);
}

TEST_F(TrajectoryIoTest, KittiRowMajorLayout) {
  // Translation in the 4th, 8th and 12th numbers; rotation rows as written.
  const std::string p =
      tmp.write("kitti_layout.txt", "0 -1 0 10 1 0 0 20 0 0 1 30\n" + kIdentity12 + "\n");
  const Trajectory t = cnnsvo::io::readTrajectory(p);
  ASSERT_EQ(t.size(), 2u);
  EXPECT_EQ(t.poses[0].translation(), Vec3(10, 20, 30));
  EXPECT_LT((t.poses[0].rotation() * Vec3::UnitX() - Vec3::UnitY()).norm(), 1e-15);
  EXPECT_EQ(t.frame_indices, (std::vector<long>{0, 1}));
}

TEST_F(TrajectoryIoTest, WriteRequiresTimesAndIndicesAndAWritablePath) {
  Trajectory t;
  t.poses.push_back(SE3());
  EXPECT_CONTAINS(inputErrorOf([&] {
                    cnnsvo::io::writeTrajectory(tmp.file("a.txt"), t, TrajectoryFormat::Tum);
                  }),
                  tmp.file("a.txt"));
  EXPECT_THROW(cnnsvo::io::writeTrajectory(tmp.file("b.txt"), t, TrajectoryFormat::KittiTime),
               InputError);
  EXPECT_THROW(cnnsvo::io::writeTrajectory(tmp.file("c.txt"), t, TrajectoryFormat::Euroc),
               InputError);
  EXPECT_THROW(cnnsvo::io::writeTrajectory(tmp.file("d.txt"), t, TrajectoryFormat::KittiIndex),
               InputError);
  const std::string unwritable = tmp.file("no_such_folder/e.txt");
  EXPECT_CONTAINS(
      inputErrorOf([&] { cnnsvo::io::writeTrajectory(unwritable, t, TrajectoryFormat::Kitti); }),
      unwritable);
  // A full disk: the open succeeds and the buffered write fails when it is flushed.
  if (std::filesystem::exists("/dev/full")) {
    EXPECT_CONTAINS(inputErrorOf([&] { cnnsvo::io::writeTrajectory("/dev/full", t, TrajectoryFormat::Kitti); }),
                    "disk full");
  }
}

TEST_F(TrajectoryIoTest, AttachTimesByLineOrFrameIndex) {
  const std::string times = tmp.write("times.txt", "0.0\n0.1\n0.2\n0.3\n0.4\n0.5\n");
  Trajectory plain;
  plain.poses.assign(3, SE3());
  plain.source = "plain";
  cnnsvo::io::attachTimes(plain, times);
  EXPECT_EQ(plain.times, (std::vector<double>{0.0, 0.1, 0.2}));

  // kitti-index: pose k takes the time of frame frame_indices[k].
  const std::string p = tmp.write("indexed.txt", "1 " + kIdentity12 + "\n4 " + kIdentity12 + "\n");
  Trajectory indexed = cnnsvo::io::readTrajectory(p);
  cnnsvo::io::attachTimes(indexed, times);
  EXPECT_EQ(indexed.times, (std::vector<double>{0.1, 0.4}));

  // A frame index beyond the times file is an error naming the times file.
  const std::string far = tmp.write("far.txt", "1 " + kIdentity12 + "\n9 " + kIdentity12 + "\n");
  Trajectory beyond = cnnsvo::io::readTrajectory(far);
  EXPECT_CONTAINS(inputErrorOf([&] { cnnsvo::io::attachTimes(beyond, times); }), times);

  // A file with its own times (TUM) keeps them: a times file for it is refused, not applied
  // (it once replaced them and re-paired the trajectory without a word).
  const std::string tum = tmp.write("own.tum", "5.0 0 0 0 0 0 0 1\n5.1 1 0 0 0 0 0 1\n");
  Trajectory stamped = cnnsvo::io::readTrajectory(tum);
  const std::string msg = inputErrorOf([&] { cnnsvo::io::attachTimes(stamped, times); });
  EXPECT_CONTAINS(msg, times);
  EXPECT_CONTAINS(msg, "which has its own times");
  EXPECT_EQ(stamped.times, (std::vector<double>{5.0, 5.1}));
}

// ---------------------------------------------------------------------------------------------
// Bad input: InputError naming the file and, where there is one, the line.

TEST_F(TrajectoryIoTest, MalformedNumberNamesFileAndLine) {
  const std::string p = tmp.write(
      "malformed.txt", kIdentity12 + "\n" + kIdentity12 + "\n1.0 abc 0 0 0 1 0 0 0 0 1 0\n");
  const std::string msg = inputErrorOf([&] { cnnsvo::io::readTrajectory(p); });
  EXPECT_CONTAINS(msg, p + ":3");
  EXPECT_CONTAINS(msg, "abc");
  EXPECT_CONTAINS(msg, "expected");
  // With the format given, the same.
  EXPECT_CONTAINS(inputErrorOf([&] { cnnsvo::io::readTrajectory(p, TrajectoryFormat::Kitti); }),
                  p + ":3");
  // And at the text table level, the column is named.
  EXPECT_CONTAINS(inputErrorOf([&] { cnnsvo::io::readTextTable(p); }), "column 2");
  EXPECT_CONTAINS(inputErrorOf([&] { cnnsvo::io::readTextTable(fs::path(p).parent_path().string()); }),
                  "found a folder");
  // A number below the normal range is a number (strtod's ERANGE for underflow); one beyond
  // the largest double is not.
  const std::string tiny = tmp.write("tiny.txt", "1e-310 2\n");
  EXPECT_EQ(cnnsvo::io::readTextTable(tiny).rows.at(0).values.at(0), std::strtod("1e-310", nullptr));
  const std::string huge = tmp.write("huge.txt", "1 1e999\n");
  EXPECT_CONTAINS(inputErrorOf([&] { cnnsvo::io::readTextTable(huge); }), huge + ":1");
}

TEST_F(TrajectoryIoTest, WrongColumnCountNamesFileAndLine) {
  const std::string p =
      tmp.write("columns.txt", kIdentity12 + "\n1 0 0 0 0 1 0 0 0 0 1\n" + kIdentity12 + "\n");
  const std::string msg = inputErrorOf([&] { cnnsvo::io::readTrajectory(p); });
  EXPECT_CONTAINS(msg, p + ":2");
  EXPECT_CONTAINS(msg, "12");
  EXPECT_CONTAINS(msg, "11");
  // A TUM file read as KITTI.
  const std::string tum = tmp.write("tum_as_kitti.txt", "1.5 1 2 3 0 0 0 1\n");
  EXPECT_CONTAINS(inputErrorOf([&] { cnnsvo::io::readTrajectory(tum, TrajectoryFormat::Kitti); }),
                  tum + ":1");
}

TEST_F(TrajectoryIoTest, NaNInTumNamesFileAndLine) {
  const std::string p = tmp.write("nan.txt", "# header\n1.0 1 2 3 0 0 0 1\n2.0 1 nan 3 0 0 0 1\n");
  const std::string msg = inputErrorOf([&] { cnnsvo::io::readTrajectory(p); });
  EXPECT_CONTAINS(msg, p + ":3");
  const std::string inf = tmp.write("inf.txt", "1.0 1 2 3 0 0 0 1\n2.0 1 2 inf 0 0 0 1\n");
  EXPECT_CONTAINS(inputErrorOf([&] { cnnsvo::io::readTrajectory(inf, TrajectoryFormat::Tum); }),
                  inf + ":2");
}

TEST_F(TrajectoryIoTest, TimesMustIncreaseLineByLine) {
  EXPECT_EQ(cnnsvo::io::readTimes(tmp.write("ok.txt", "0.0\n# gap\n0.1\n5.0\n")).size(), 3u);
  const std::string same = tmp.write("same.txt", "0.0\n0.1\n0.1\n");
  EXPECT_CONTAINS(inputErrorOf([&] { cnnsvo::io::readTimes(same); }), same + ":3: timestamp");
  const std::string earlier = tmp.write("earlier.txt", "0.2\n\n0.1\n");
  EXPECT_CONTAINS(inputErrorOf([&] { cnnsvo::io::readTimes(earlier); }), earlier + ":3: timestamp");
  EXPECT_CONTAINS(inputErrorOf([&] { cnnsvo::io::readTimes(earlier); }), "previous line's 0.2, found 0.1");
}

TEST_F(TrajectoryIoTest, EmptyAndCommentOnlyFiles) {
  const std::string empty = tmp.write("empty.txt", "");
  EXPECT_CONTAINS(inputErrorOf([&] { cnnsvo::io::readTrajectory(empty); }), empty);
  EXPECT_CONTAINS(inputErrorOf([&] { cnnsvo::io::readTrajectory(empty, TrajectoryFormat::Tum); }),
                  empty);
  const std::string comments = tmp.write("comments.txt", "# only\n\n   \n# comments\n");
  EXPECT_CONTAINS(inputErrorOf([&] { cnnsvo::io::readTrajectory(comments); }), comments);
  EXPECT_CONTAINS(inputErrorOf([&] { cnnsvo::io::readTimes(comments); }), comments);
  const std::string missing = tmp.file("does_not_exist.txt");
  EXPECT_CONTAINS(inputErrorOf([&] { cnnsvo::io::readTrajectory(missing); }), missing);
}


TEST_F(TrajectoryIoTest, AFileWithoutLineBreaksIsRefusedAtTheLineCapNotReadIntoMemory) {
  // /dev/zero given as a trajectory was read into one string until memory ran out.
  if (fs::exists("/dev/zero")) {
    for (const std::optional<TrajectoryFormat> format :
         {std::optional<TrajectoryFormat>(), std::optional(TrajectoryFormat::Kitti), std::optional(TrajectoryFormat::Euroc)}) {
      const std::string e = inputErrorOf([&] { cnnsvo::io::readTrajectory("/dev/zero", format); });
      EXPECT_CONTAINS(e, "/dev/zero: line length: expected a text file, lines of at most 1048576 characters");
    }
  }
  // The cap's edge: a line of exactly max_chars reads, one more character is refused; lines
  // read as std::getline reads them (a last line without '\n', a kept '\r').
  std::istringstream ok("abc\nde\r\nfgh");
  std::string line;
  ASSERT_TRUE(cnnsvo::io::readTextLine(ok, line, "ok", 3));
  EXPECT_EQ(line, "abc");
  ASSERT_TRUE(cnnsvo::io::readTextLine(ok, line, "ok", 3));
  EXPECT_EQ(line, "de\r");
  ASSERT_TRUE(cnnsvo::io::readTextLine(ok, line, "ok", 3));
  EXPECT_EQ(line, "fgh");
  EXPECT_FALSE(cnnsvo::io::readTextLine(ok, line, "ok", 3));
  EXPECT_TRUE(ok.eof());
  std::istringstream long_line("abcd\n");
  EXPECT_CONTAINS(inputErrorOf([&] { cnnsvo::io::readTextLine(long_line, line, "long.txt", 3); }),
                  "long.txt: line length: expected a text file, lines of at most 3 characters");
  // A binary file of a few MiB without a newline, as a times file and a KITTI calib.txt.
  const std::string zeros = tmp.write("zeros.txt", std::string(3u << 20, '\0'));
  EXPECT_CONTAINS(inputErrorOf([&] { cnnsvo::io::readTimes(zeros); }), zeros + ": line length");
  EXPECT_CONTAINS(inputErrorOf([&] { cnnsvo::io::loadKittiCalib(zeros, 0, 1241, 376); }), zeros + ": line length");
}
TEST_F(TrajectoryIoTest, NonRotationInKittiNamesFileAndLine) {
  const std::string p = tmp.write("scaled.txt", kIdentity12 + "\n2 0 0 0 0 2 0 0 0 0 2 0\n");
  const std::string msg = inputErrorOf([&] { cnnsvo::io::readTrajectory(p); });
  EXPECT_CONTAINS(msg, p + ":2");
  EXPECT_CONTAINS(msg, "rotation");
  const std::string reflection =
      tmp.write("reflection.txt", "0 " + kIdentity12 + "\n1 1 0 0 0 0 1 0 0 0 0 -1 0\n");
  EXPECT_CONTAINS(inputErrorOf([&] { cnnsvo::io::readTrajectory(reflection); }), reflection + ":2");
}

TEST_F(TrajectoryIoTest, KittiIndexMustIncreaseAndBeNonNegativeIntegers) {
  const std::string p = tmp.write(
      "decreasing.txt", "5 " + kIdentity12 + "\n6 " + kIdentity12 + "\n4 " + kIdentity12 + "\n");
  EXPECT_CONTAINS(inputErrorOf([&] { cnnsvo::io::readTrajectory(p); }), p + ":3");
  const std::string repeated =
      tmp.write("repeated.txt", "5 " + kIdentity12 + "\n5 " + kIdentity12 + "\n");
  EXPECT_CONTAINS(inputErrorOf([&] { cnnsvo::io::readTrajectory(repeated); }), repeated + ":2");
  const std::string real = tmp.write("real.txt", "0.5 " + kIdentity12 + "\n");
  EXPECT_CONTAINS(
      inputErrorOf([&] { cnnsvo::io::readTrajectory(real, TrajectoryFormat::KittiIndex); }),
      real + ":1");
  const std::string negative = tmp.write("negative.txt", "-1 " + kIdentity12 + "\n");
  EXPECT_CONTAINS(
      inputErrorOf([&] { cnnsvo::io::readTrajectory(negative, TrajectoryFormat::KittiIndex); }),
      negative + ":1");
}

TEST_F(TrajectoryIoTest, NonUnitQuaternionInTumNamesFileAndLine) {
  const std::string p = tmp.write("twos.txt", "1.0 0 0 0 0 0 0 1\n2 2 2 2 2 2 2 2\n");
  const std::string msg = inputErrorOf([&] { cnnsvo::io::readTrajectory(p); });
  EXPECT_CONTAINS(msg, p + ":2");
  EXPECT_CONTAINS(msg, "quaternion");
  const std::string zero = tmp.write("zero_q.txt", "1.0 0 0 0 0 0 0 0\n");
  EXPECT_CONTAINS(inputErrorOf([&] { cnnsvo::io::readTrajectory(zero); }), zero + ":1");
  // 5 % off is refused, not normalised away; 0.1 % (a quaternion printed with 3 digits) is read.
  const std::string long_q = tmp.write("long_q.txt", "1.0 0 0 0 0 0 0 1.05\n");
  EXPECT_CONTAINS(inputErrorOf([&] { cnnsvo::io::readTrajectory(long_q); }), long_q + ":1");
  const std::string short_q = tmp.write("short_q.txt", "1.0 0 0 0 0 0 0.001 0.999\n");
  EXPECT_EQ(cnnsvo::io::readTrajectory(short_q).size(), 1u);
}

TEST_F(TrajectoryIoTest, AttachTimesWithTooFewTimes) {
  const std::string poses =
      tmp.write("three.txt", kIdentity12 + "\n" + kIdentity12 + "\n" + kIdentity12 + "\n");
  const std::string times = tmp.write("two_times.txt", "0.0\n0.1\n");
  Trajectory t = cnnsvo::io::readTrajectory(poses);
  const std::string msg = inputErrorOf([&] { cnnsvo::io::attachTimes(t, times); });
  EXPECT_CONTAINS(msg, times);
  EXPECT_CONTAINS(msg, "at least 3 times");
  EXPECT_FALSE(t.hasTimes());  // left unchanged
  const std::string two_columns = tmp.write("two_columns.txt", "0.0 1\n0.1 2\n0.2 3\n");
  EXPECT_CONTAINS(inputErrorOf([&] { cnnsvo::io::attachTimes(t, two_columns); }),
                  two_columns + ":1");
}

TEST(TrajectoryFormatNames, ParseAndNameRoundTrip) {
  for (TrajectoryFormat f :
       {TrajectoryFormat::Kitti, TrajectoryFormat::KittiIndex, TrajectoryFormat::KittiTime,
        TrajectoryFormat::Tum, TrajectoryFormat::Euroc})
    EXPECT_EQ(cnnsvo::io::parseTrajectoryFormat(cnnsvo::io::formatName(f)), f);
  EXPECT_EQ(cnnsvo::io::formatName(TrajectoryFormat::KittiIndex), "kitti-index");
  const std::string msg = inputErrorOf([] { cnnsvo::io::parseTrajectoryFormat("g2o"); });
  EXPECT_CONTAINS(msg, "g2o");
  EXPECT_CONTAINS(msg, "kitti-index");
  EXPECT_THROW(cnnsvo::io::parseTrajectoryFormat(""), InputError);
  EXPECT_THROW(cnnsvo::io::parseTrajectoryFormat("KITTI"), InputError);
}

TEST(InputErrorMessage, IsSourceFieldExpected) {
  const InputError e("file.txt:3", "column 2", "a number");
  EXPECT_EQ(std::string(e.what()), "file.txt:3: column 2: expected a number");
  EXPECT_EQ(e.source(), "file.txt:3");
  EXPECT_EQ(e.field(), "column 2");
  EXPECT_EQ(e.expected(), "a number");
}

// ---------------------------------------------------------------------------------------------
// Camera files

const char* kKitti00Calib =
    "P0: 7.188560000000e+02 0.000000000000e+00 6.071928000000e+02 0.000000000000e+00 "
    "0.000000000000e+00 7.188560000000e+02 1.852157000000e+02 0.000000000000e+00 "
    "0.000000000000e+00 0.000000000000e+00 1.000000000000e+00 0.000000000000e+00\n"
    "P1: 7.188560000000e+02 0.000000000000e+00 6.071928000000e+02 -3.861448000000e+02 "
    "0.000000000000e+00 7.188560000000e+02 1.852157000000e+02 0.000000000000e+00 "
    "0.000000000000e+00 0.000000000000e+00 1.000000000000e+00 0.000000000000e+00\n"
    "P2: 7.188560000000e+02 0.000000000000e+00 6.071928000000e+02 4.538225000000e+01 "
    "0.000000000000e+00 7.188560000000e+02 1.852157000000e+02 -1.130887000000e-01 "
    "0.000000000000e+00 0.000000000000e+00 1.000000000000e+00 3.779761000000e-03\n"
    "P3: 7.188560000000e+02 0.000000000000e+00 6.071928000000e+02 -3.372877000000e+02 "
    "0.000000000000e+00 7.188560000000e+02 1.852157000000e+02 2.369057000000e+00 "
    "0.000000000000e+00 0.000000000000e+00 1.000000000000e+00 4.915215000000e-03\n"
    "Tr: 4.276802385584e-04 -9.999672484946e-01 -8.084491683471e-03 -1.198459927713e-02 "
    "-7.210626507497e-03 8.081198471645e-03 -9.999413164504e-01 -5.403984729748e-02 "
    "9.999738645903e-01 4.859485810390e-04 -7.206933692422e-03 -2.921968648686e-01\n";

TEST_F(TrajectoryIoTest, LoadKittiCalib) {
  const std::string calib = tmp.write("calib.txt", kKitti00Calib);
  for (int camera : {0, 2}) {
    const auto cam = cnnsvo::io::loadKittiCalib(calib, camera, 1241, 376);
    EXPECT_EQ(cam.width(), 1232);
    EXPECT_EQ(cam.height(), 376);
    EXPECT_DOUBLE_EQ(cam.fx(), 718.856);
    EXPECT_DOUBLE_EQ(cam.fy(), 718.856);
    EXPECT_DOUBLE_EQ(cam.cx(), 607.1928);
    EXPECT_DOUBLE_EQ(cam.cy(), 185.2157);
    EXPECT_TRUE(cam.distortion().isZero());
  }
  EXPECT_EQ(cnnsvo::io::loadKittiCalib(calib, 0, 1226, 370).width(), 1216);
  EXPECT_EQ(cnnsvo::io::loadKittiCalib(calib, 0, 1216, 370).width(), 1216);
  // A skew, or a third row other than (0 0 1), is no pinhole camera: refused, not ignored.
  for (const auto& [from, to] : {std::pair<std::string, std::string>{"P0: 7.188560000000e+02 0.000000000000e+00",
                                                                     "P0: 7.188560000000e+02 3.000000000000e+02"},
                                 {"0.000000000000e+00 0.000000000000e+00 1.000000000000e+00 0.000000000000e+00\nP1",
                                  "0.000000000000e+00 5.000000000000e+00 1.000000000000e+00 0.000000000000e+00\nP1"}}) {
    std::string text = kKitti00Calib;
    ASSERT_NE(text.find(from), std::string::npos) << from;
    text.replace(text.find(from), from.size(), to);
    const std::string bad = tmp.write("calib_bad_p0.txt", text);
    EXPECT_CONTAINS(inputErrorOf([&] { cnnsvo::io::loadKittiCalib(bad, 0, 1241, 376); }), bad + ":1: P0:");
  }
  // P0 twice: the first was kept silently.
  std::string twice = kKitti00Calib;
  twice += twice.substr(0, twice.find('\n') + 1);
  const std::string p0_twice = tmp.write("calib_p0_twice.txt", twice);
  EXPECT_CONTAINS(inputErrorOf([&] { cnnsvo::io::loadKittiCalib(p0_twice, 0, 1241, 376); }),
                  p0_twice + ":6: P0:: expected one line 'P0:' (the first is line 1)");
  EXPECT_EQ(cnnsvo::io::loadKittiCalib(p0_twice, 2, 1241, 376).fx(), 718.856) << "another camera's line is one";
  // Narrower than 16 px the crop leaves nothing: the width is named, not a camera field.
  EXPECT_CONTAINS(inputErrorOf([&] { cnnsvo::io::loadKittiCalib(calib, 0, 15, 8); }), "image width");

  // Missing P2 line.
  std::string without_p2 = kKitti00Calib;
  const auto p2 = without_p2.find("P2:");
  without_p2.erase(p2, without_p2.find('\n', p2) - p2 + 1);
  const std::string no_p2 = tmp.write("calib_no_p2.txt", without_p2);
  EXPECT_NO_THROW(cnnsvo::io::loadKittiCalib(no_p2, 0, 1241, 376));
  const std::string msg = inputErrorOf([&] { cnnsvo::io::loadKittiCalib(no_p2, 2, 1241, 376); });
  EXPECT_CONTAINS(msg, "P2:");
  EXPECT_CONTAINS(msg, no_p2);

  // Missing file.
  const std::string missing = tmp.file("nowhere/calib.txt");
  EXPECT_CONTAINS(inputErrorOf([&] { cnnsvo::io::loadKittiCalib(missing, 0, 1241, 376); }),
                  missing);

  // A short or malformed P line names the line.
  const std::string short_p0 =
      tmp.write("calib_short.txt", "P0: 718.856 0 607.1928 0 0 718.856 185.2157 0 0 0 1\n");
  EXPECT_CONTAINS(inputErrorOf([&] { cnnsvo::io::loadKittiCalib(short_p0, 0, 1241, 376); }),
                  short_p0 + ":1");
  const std::string bad_p0 =
      tmp.write("calib_bad.txt", "P0: 718.856 0 607.1928 0 0 x 185.2157 0 0 0 1 0\n");
  EXPECT_CONTAINS(inputErrorOf([&] { cnnsvo::io::loadKittiCalib(bad_p0, 0, 1241, 376); }),
                  bad_p0 + ":1");
  EXPECT_CONTAINS(inputErrorOf([&] { cnnsvo::io::loadKittiCalib(short_p0, 0, 1241, 376); }), "found 11");
  EXPECT_CONTAINS(inputErrorOf([&] { cnnsvo::io::loadKittiCalib(bad_p0, 0, 1241, 376); }), "found 'x' as number 6");
  // A NaN is named as one (it read as a short line).
  const std::string nan_p0 = tmp.write("calib_nan.txt", "P0: nan 0 607.1928 0 0 718.856 185.2157 0 0 0 1 0\n");
  EXPECT_CONTAINS(inputErrorOf([&] { cnnsvo::io::loadKittiCalib(nan_p0, 0, 1241, 376); }),
                  "12 finite numbers of a 3x4 projection matrix, found 'nan' as number 1");
}

const std::string kGoodYaml =
    "cam_model: Pinhole\ncam_width: 752\ncam_height: 480\ncam_fx: 458.654\ncam_fy: 457.296\n"
    "cam_cx: 367.215\ncam_cy: 248.375\ncam_d0: -0.28340811\ncam_d1: 0.07395907\n"
    "cam_d2: 0.00019359\ncam_d3: 1.76187114e-05\n";

std::string yamlWithout(const std::string& key) {
  std::string y = kGoodYaml;
  const auto at = y.find(key + ":");
  y.erase(at, y.find('\n', at) - at + 1);
  return y;
}

std::string yamlWith(const std::string& key, const std::string& value) {
  std::string y = kGoodYaml;
  const auto at = y.find(key + ":");
  if (at == std::string::npos) return y + key + ": " + value + "\n";
  const auto end = y.find('\n', at);
  y.replace(at, end - at, key + ": " + value);
  return y;
}

TEST_F(TrajectoryIoTest, LoadCameraYaml) {
  const auto cam = cnnsvo::io::loadCameraYaml(tmp.write("good.yaml", kGoodYaml));
  EXPECT_EQ(cam.width(), 752);
  EXPECT_EQ(cam.height(), 480);
  EXPECT_DOUBLE_EQ(cam.fx(), 458.654);
  EXPECT_DOUBLE_EQ(cam.fy(), 457.296);
  EXPECT_DOUBLE_EQ(cam.cx(), 367.215);
  EXPECT_DOUBLE_EQ(cam.cy(), 248.375);
  EXPECT_DOUBLE_EQ(cam.distortion().k1, -0.28340811);
  EXPECT_DOUBLE_EQ(cam.distortion().k2, 0.07395907);
  EXPECT_DOUBLE_EQ(cam.distortion().p1, 0.00019359);
  EXPECT_DOUBLE_EQ(cam.distortion().p2, 1.76187114e-05);
  EXPECT_EQ(cam.distortion().k3, 0.0);
  const auto with_k3 = cnnsvo::io::loadCameraYaml(tmp.write("k3.yaml", yamlWith("cam_d4", "0.01")));
  EXPECT_DOUBLE_EQ(with_k3.distortion().k3, 0.01);
  // cam_model is optional.
  EXPECT_NO_THROW(cnnsvo::io::loadCameraYaml(tmp.write("nomodel.yaml", yamlWithout("cam_model"))));
}

TEST_F(TrajectoryIoTest, LoadCameraYamlErrors) {
  const std::string no_fx = tmp.write("no_fx.yaml", yamlWithout("cam_fx"));
  std::string msg = inputErrorOf([&] { cnnsvo::io::loadCameraYaml(no_fx); });
  EXPECT_CONTAINS(msg, "cam_fx");
  EXPECT_CONTAINS(msg, no_fx);

  const std::string negative_fx = tmp.write("neg_fx.yaml", yamlWith("cam_fx", "-5"));
  msg = inputErrorOf([&] { cnnsvo::io::loadCameraYaml(negative_fx); });
  EXPECT_CONTAINS(msg, "cam_fx");
  EXPECT_CONTAINS(msg, negative_fx);

  // Under 1 px (1e-300 passed): refused; 1 px is the smallest accepted.
  const std::string tiny_fy = tmp.write("tiny_fy.yaml", yamlWith("cam_fy", "1e-300"));
  EXPECT_CONTAINS(inputErrorOf([&] { cnnsvo::io::loadCameraYaml(tiny_fy); }),
                  "cam_fy: expected a finite focal length of 1 px to 1000 image heights");
  EXPECT_EQ(cnnsvo::io::loadCameraYaml(tmp.write("one_px.yaml", yamlWith("cam_fx", "1"))).fx(), 1.0);

  const std::string text_fx = tmp.write("text_fx.yaml", yamlWith("cam_fx", "wide"));
  EXPECT_CONTAINS(inputErrorOf([&] { cnnsvo::io::loadCameraYaml(text_fx); }), "cam_fx");

  const std::string zero_width = tmp.write("zero_w.yaml", yamlWith("cam_width", "0"));
  EXPECT_CONTAINS(inputErrorOf([&] { cnnsvo::io::loadCameraYaml(zero_width); }), "cam_width");

  const std::string fisheye = tmp.write("fisheye.yaml", yamlWith("cam_model", "Fisheye"));
  msg = inputErrorOf([&] { cnnsvo::io::loadCameraYaml(fisheye); });
  EXPECT_CONTAINS(msg, "cam_model");
  EXPECT_CONTAINS(msg, "Fisheye");

  const std::string syntax = tmp.write("syntax.yaml", "cam_width: [752\ncam_height: 480\n");
  EXPECT_CONTAINS(inputErrorOf([&] { cnnsvo::io::loadCameraYaml(syntax); }), syntax);

  const std::string not_a_map = tmp.write("list.yaml", "- 1\n- 2\n");
  EXPECT_CONTAINS(inputErrorOf([&] { cnnsvo::io::loadCameraYaml(not_a_map); }), not_a_map);

  const std::string missing = tmp.file("nowhere.yaml");
  EXPECT_CONTAINS(inputErrorOf([&] { cnnsvo::io::loadCameraYaml(missing); }), missing);

  // A misspelt camera key (the distortion would be silently 0) and a repeated one are refused;
  // keys of other names are the file's own.
  const std::string misspelt = tmp.write("k1.yaml", kGoodYaml + "cam_k1: -0.3\n");
  msg = inputErrorOf([&] { cnnsvo::io::loadCameraYaml(misspelt); });
  EXPECT_CONTAINS(msg, misspelt + ": cam_k1");
  EXPECT_CONTAINS(msg, "cam_d0");
  const std::string twice = tmp.write("twice.yaml", kGoodYaml + "cam_fx: 500\n");
  EXPECT_CONTAINS(inputErrorOf([&] { cnnsvo::io::loadCameraYaml(twice); }), twice + ": cam_fx: expected each key once");
  EXPECT_NO_THROW(cnnsvo::io::loadCameraYaml(tmp.write("other.yaml", kGoodYaml + "rate_hz: 20\n")));
}

// ---------------------------------------------------------------------------------------------
// Reference files in the data folder

class ReferenceData : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = CNNSVO_DATA_DIR;
    if (!fs::is_directory(dir_)) GTEST_SKIP() << "reference data not found at " << dir_;
  }
  std::string data(const std::string& relative) const {
    const fs::path p = fs::path(dir_) / relative;
    EXPECT_TRUE(fs::exists(p)) << p;
    return p.string();
  }

 private:
  std::string dir_;
};

TEST_F(ReferenceData, KittiGroundTruth00) {
  const std::string path = data("kitti_gt/00.txt");
  EXPECT_EQ(cnnsvo::io::detectTrajectoryFormat(path), TrajectoryFormat::Kitti);
  Trajectory t = cnnsvo::io::readTrajectory(path);
  ASSERT_EQ(t.size(), 4541u);
  // Identity as the file writes it (7 significant digits: 9.999999e-01, 2.392370e-10).
  EXPECT_LT((t.poses.front().matrix() - Eigen::Matrix4d::Identity()).cwiseAbs().maxCoeff(), 1e-6);
  EXPECT_FALSE(t.hasTimes());
  EXPECT_EQ(t.frame_indices.front(), 0);
  EXPECT_EQ(t.frame_indices.back(), 4540);
  cnnsvo::io::attachTimes(t, data("kitti_gt/00_times.txt"));
  ASSERT_EQ(t.times.size(), 4541u);
  EXPECT_EQ(t.times[0], 0.0);
  EXPECT_EQ(t.times[1], 1.037359e-01);
}

TEST_F(ReferenceData, RobotCarGroundTruth00) {
  const std::string path = data("robotcar_gt/00.txt");
  EXPECT_EQ(cnnsvo::io::detectTrajectoryFormat(path), TrajectoryFormat::KittiTime);
  const Trajectory t = cnnsvo::io::readTrajectory(path);
  ASSERT_EQ(t.size(), 3874u);
  ASSERT_EQ(t.times.size(), 3874u);
  EXPECT_EQ(t.times.front(), 0.0);
  EXPECT_EQ(t.times.back(), 256.77768);
  EXPECT_LT((t.poses.back().translation() - Vec3(-7.76792179076, 10.2171476761, 10.8030453725))
                .cwiseAbs()
                .maxCoeff(),
            1e-9);
  EXPECT_FALSE(t.hasFrameIndices());
}

TEST_F(ReferenceData, KittiOdomEvalIndexedTrajectory) {
  const std::string path = data("trajectories/kittiodomeval_example0_09.txt");
  EXPECT_EQ(cnnsvo::io::detectTrajectoryFormat(path), TrajectoryFormat::KittiIndex);
  const Trajectory t = cnnsvo::io::readTrajectory(path);
  ASSERT_EQ(t.size(), 1589u);
  ASSERT_EQ(t.frame_indices.size(), 1589u);
  EXPECT_EQ(t.frame_indices.front(), 2);
  EXPECT_EQ(t.frame_indices.back(), 1590);
  EXPECT_FALSE(t.hasTimes());
}

TEST_F(ReferenceData, TumTrajectories) {
  struct Case {
    const char* file;
    size_t poses;
  };
  for (const Case& c : {Case{"trajectories/evo_fr2_desk_groundtruth.txt", 20957},
                        Case{"trajectories/evo_fr2_desk_ORB.txt", 2893},
                        Case{"trajectories/cnnsvo_kitti00_keyframes_tum.txt", 2126}}) {
    SCOPED_TRACE(c.file);
    const std::string path = data(c.file);
    EXPECT_EQ(cnnsvo::io::detectTrajectoryFormat(path), TrajectoryFormat::Tum);
    const Trajectory t = cnnsvo::io::readTrajectory(path);
    EXPECT_EQ(t.size(), c.poses);
    EXPECT_EQ(t.times.size(), c.poses);
  }
}

TEST_F(ReferenceData, CameraYamls) {
  const auto kitti = cnnsvo::io::loadCameraYaml(data("calib/camera_kitti00-02.yaml"));
  EXPECT_EQ(kitti.width(), 1232);
  EXPECT_EQ(kitti.height(), 376);
  EXPECT_DOUBLE_EQ(kitti.fx(), 718.856);
  EXPECT_DOUBLE_EQ(kitti.cx(), 607.1928);
  const auto robotcar = cnnsvo::io::loadCameraYaml(data("calib/camera_oxford_robotcar.yaml"));
  EXPECT_EQ(robotcar.width(), 1248);
  EXPECT_EQ(robotcar.height(), 376);
  EXPECT_DOUBLE_EQ(robotcar.fx(), 964.828979);
}

}  // namespace
