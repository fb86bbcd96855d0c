// Evaluation against independent oracles: exact Umeyama recovery on synthetic points, and the
// numbers evo, kitti-odom-eval and the KITTI devkit compute for the reference trajectories in
// ../shared/data, as recomputed by tools/reference/eval_reference.py (numpy; values copied from
// tools/reference/eval_reference_values.txt).
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <opencv2/imgcodecs.hpp>
#include <random>
#include <sstream>

#include "cnnsvo/error.hpp"
#include "cnnsvo/eval/convergence_plot.hpp"
#include "cnnsvo/eval/error_plot.hpp"
#include "cnnsvo/eval/plot_file.hpp"
#include "cnnsvo/eval/report.hpp"
#include "cnnsvo/eval/trajectory_plot.hpp"
#include "cnnsvo/statistics.hpp"
#include "temp_dir.hpp"

using namespace cnnsvo;
using geometry::Mat3;
using geometry::SE3;
using geometry::SO3;
using geometry::Vec3;
namespace fs = std::filesystem;

namespace {
const fs::path kData = CNNSVO_DATA_DIR;

#define REQUIRE_DATA()                                                                     \
  if (!fs::exists(kData / "trajectories"))                                                \
  GTEST_SKIP() << "reference data not found at " << kData << " (set -DCNNSVO_DATA_DIR)"

// Relative agreement to 1e-6 (the bar), absolute floor for values near zero.
void expectRel(double actual, double expected, const char* what, double rel = 1e-6) {
  EXPECT_NEAR(actual, expected, rel * std::abs(expected) + 1e-12) << what;
}

io::Trajectory readData(const std::string& rel, const std::string& times = "") {
  io::Trajectory t = io::readTrajectory((kData / rel).string());
  if (!times.empty()) io::attachTimes(t, (kData / times).string());
  return t;
}

eval::Evaluation run(const io::Trajectory& est, const io::Trajectory& ref, eval::AlignmentKind a,
                     bool segments = false, std::optional<double> rpe = std::nullopt,
                     eval::DeltaUnit unit = eval::DeltaUnit::Frames) {
  eval::EvaluationOptions o;
  o.alignment = a;
  o.kitti_segments = segments;
  o.rpe_delta = rpe;
  o.rpe_unit = unit;
  return eval::evaluate(est, ref, o);
}

std::vector<Vec3> randomPoints(std::mt19937& rng, int n) {
  std::uniform_real_distribution<double> u(-20, 20);
  std::vector<Vec3> p;
  for (int i = 0; i < n; ++i) p.emplace_back(u(rng), u(rng), u(rng));
  return p;
}
}  // namespace

TEST(Umeyama, RecoversKnownSimilarityExactly) {
  std::mt19937 rng(3);
  const auto est = randomPoints(rng, 50);
  const SO3 R = SO3::exp({0.3, -1.2, 2.0});
  const Vec3 t(4, -7, 1.5);
  const double s = 3.7;
  std::vector<Vec3> ref;
  for (const auto& p : est) ref.push_back(s * (R * p) + t);
  const eval::Similarity sim = eval::umeyama(est, ref, true);
  EXPECT_NEAR(sim.scale, s, 1e-12);
  EXPECT_LT((sim.R - R.matrix()).cwiseAbs().maxCoeff(), 1e-12);
  EXPECT_LT((sim.t - t).norm(), 1e-10);
}

TEST(Umeyama, RigidAlignmentKeepsUnitScale) {
  std::mt19937 rng(4);
  const auto est = randomPoints(rng, 10);
  const SO3 R = SO3::exp({-0.5, 0.1, 0.7});
  std::vector<Vec3> ref;
  for (const auto& p : est) ref.push_back(R * p + Vec3(1, 2, 3));
  const eval::Similarity sim = eval::umeyama(est, ref, false);
  EXPECT_EQ(sim.scale, 1.0);
  for (size_t i = 0; i < est.size(); ++i) EXPECT_LT((sim.apply(est[i]) - ref[i]).norm(), 1e-10);
}

TEST(Umeyama, ReflectionIsNotReturned) {
  // A mirrored point set: the best proper rotation, never a reflection (det +1).
  std::mt19937 rng(5);
  const auto est = randomPoints(rng, 20);
  std::vector<Vec3> ref;
  for (const auto& p : est) ref.emplace_back(-p.x(), p.y(), p.z());
  EXPECT_NEAR(eval::umeyama(est, ref, true).R.determinant(), 1.0, 1e-12);
}

TEST(Umeyama, MirroredPointsKnownScaleAndError) {
  // The corners of a 2 x 4 x 6 box and their mirror image in x. By hand: cov = diag(-1, 4, 9),
  // sigma_est = 14; the reflection is cancelled on the smallest singular value, so R = I and
  // s = (9 + 4 - 1) / 14 = 6/7; each corner is then off by (13/7 x, y/7, z/7), whose mean
  // square is (169 + 4 + 9) / 49. Ignoring the sign (s = 14/14) would give rmse 2.
  std::vector<Vec3> est, ref;
  for (int i = 0; i < 8; ++i) {
    const Vec3 p((i & 1) ? 1 : -1, (i & 2) ? 2 : -2, (i & 4) ? 3 : -3);
    est.push_back(p);
    ref.emplace_back(-p.x(), p.y(), p.z());
  }
  const eval::PositionError e = eval::alignedPositionError(est, ref, true);
  EXPECT_NEAR(e.alignment.scale, 6.0 / 7.0, 1e-12);
  EXPECT_NEAR((e.alignment.R - Mat3::Identity()).norm(), 0.0, 1e-12);
  EXPECT_NEAR(e.rmse, std::sqrt(182.0) / 7.0, 1e-12);
}

TEST(Umeyama, RejectsFewerThanThreePoints) {
  try {  // (two points are also collinear: the message tells which check refused them)
    eval::umeyama({{0, 0, 0}, {1, 0, 0}}, {{0, 0, 0}, {1, 0, 0}}, true);
    ADD_FAILURE() << "two points accepted";
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("at least 3"), std::string::npos) << e.what();
  }
}

TEST(Umeyama, RejectsCollinearPoints) {
  std::vector<Vec3> line;
  for (int i = 0; i < 10; ++i) line.emplace_back(i, 2.0 * i, -0.5 * i);
  try {
    eval::umeyama(line, line, true);
    FAIL() << "collinear points accepted";
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("collinear"), std::string::npos) << e.what();
  }
}

TEST(Umeyama, RejectsAReferenceThatNeverMovesButTakesAStraightOne) {
  // A standing reference took every estimate onto its point: scale 0 and an ATE of 0. A
  // straight one (a straight drive's ground truth) is determined by the estimate's spread.
  std::vector<Vec3> est, still(10, Vec3(3, -1, 2)), straight;
  for (int i = 0; i < 10; ++i) {
    est.emplace_back(i, 0.1 * (i % 3), 0.05 * (i % 2));
    straight.emplace_back(2.0 * i, 0, 0);
  }
  for (const bool with_scale : {true, false}) {
    try {
      eval::umeyama(est, still, with_scale);
      ADD_FAILURE() << "a reference that never moves accepted";
    } catch (const std::invalid_argument& e) {
      EXPECT_NE(std::string(e.what()).find("reference positions are coincident"), std::string::npos) << e.what();
    }
  }
  const eval::Similarity sim = eval::umeyama(est, straight, true);
  EXPECT_NEAR(sim.scale, 2.0, 0.05);
}

TEST(Stats, MedianAndRmseKnownAnswers) {
  const eval::ErrorStats odd = eval::computeStats({3, 1, 2});
  EXPECT_DOUBLE_EQ(odd.median, 2);
  EXPECT_DOUBLE_EQ(odd.mean, 2);
  EXPECT_DOUBLE_EQ(odd.rmse, std::sqrt(14.0 / 3.0));
  EXPECT_DOUBLE_EQ(odd.max, 3);
  const eval::ErrorStats even = eval::computeStats({4, 1, 3, 2});
  EXPECT_DOUBLE_EQ(even.median, 2.5);  // numpy: mean of the middle two
}

TEST(Association, NearestWithinTolerance) {
  io::Trajectory est, ref;
  est.times = {0.0, 0.104, 0.2, 0.5};
  ref.times = {0.0, 0.1, 0.2, 0.3, 0.4};
  est.poses.resize(est.times.size());
  ref.poses.resize(ref.times.size());
  const eval::Association a = eval::associateByTime(est, ref, 0.01);
  // 0.104 -> 0.1 (4 ms); 0.5 has no partner within 10 ms.
  EXPECT_EQ(a.est, (std::vector<size_t>{0, 1, 2}));
  EXPECT_EQ(a.ref, (std::vector<size_t>{0, 1, 2}));
  EXPECT_EQ(eval::associateByTime(est, ref, 0.001).size(), 2u);
}

TEST(Association, EvoRulesAtTheBoundaryTiesAndGaps) {
  io::Trajectory est, ref;
  est.poses.resize(2);
  ref.poses.resize(2);
  // A difference of exactly max_diff is accepted (evo: diff <= max_diff; 0.25 and 0.75 are
  // exact in binary).
  est.times = {0.0, 0.75};
  ref.times = {0.0, 1.0};
  EXPECT_EQ(eval::associateByTime(est, ref, 0.25).size(), 2u);
  EXPECT_EQ(eval::associateByTime(est, ref, 0.2).size(), 1u);
  // Equal lengths: the estimate is the short side, each of its poses takes its nearest
  // reference stamp, and both may take the same one where the reference has a gap. (With the
  // roles swapped only one pair would be found: 0.3 has no estimate stamp within 0.1.)
  est.times = {0.0, 0.05};
  ref.times = {0.0, 0.3};
  const eval::Association a = eval::associateByTime(est, ref, 0.1);
  EXPECT_EQ(a.est, (std::vector<size_t>{0, 1}));
  EXPECT_EQ(a.ref, (std::vector<size_t>{0, 0}));
  // The pairs do not depend on which short pose comes first: 0.004 keeps its nearer partner.
  est.times = {0.0, 0.004};
  ref.times = {0.003, 0.1};
  const eval::Association b = eval::associateByTime(est, ref, 0.01);
  EXPECT_EQ(b.est, (std::vector<size_t>{0, 1}));
  EXPECT_EQ(b.ref, (std::vector<size_t>{0, 0}));
}

TEST(Association, NoOverlapIsAClearError) {
  io::Trajectory est, ref;
  est.source = "est.txt";
  ref.source = "ref.txt";
  est.times = {100.0, 101.0, 102.0};
  ref.times = {0.0, 1.0, 2.0};
  est.poses.resize(3);
  ref.poses.resize(3);
  try {
    eval::associate(est, ref, 0.01);
    FAIL() << "no error";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("est.txt"), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find("overlap"), std::string::npos) << e.what();
  }
}

TEST(Association, MissingTimesNamesTheOption) {
  io::Trajectory est, ref;
  est.source = "keyframes_tum.txt";
  ref.source = "00.txt";
  est.times = {0.0, 1.0};
  est.poses.resize(2);
  ref.poses.resize(2);  // KITTI reference without times and estimate without frame indices
  try {
    eval::associate(est, ref, 0.01);
    FAIL() << "no error";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("--ref-times"), std::string::npos) << e.what();
  }
}

TEST(Rpe, MetrePairsFollowEvoPathRule) {
  // Poses 1 m apart on a line: with delta 2.5 m evo takes indices 3, 6, 9 (not 0).
  std::vector<SE3> poses;
  for (int i = 0; i < 10; ++i) poses.emplace_back(SO3(), Vec3(i, 0, 0));
  const auto pairs = eval::rpePairs(poses, 2.5, eval::DeltaUnit::Metres);
  ASSERT_EQ(pairs.size(), 2u);
  EXPECT_EQ(pairs[0], (std::pair<size_t, size_t>{3, 6}));
  EXPECT_EQ(pairs[1], (std::pair<size_t, size_t>{6, 9}));
  // A path of exactly delta counts (evo: path >= delta): 2, 4, 6, 8 for 2 m (1 + 1 is exact).
  const auto exact = eval::rpePairs(poses, 2.0, eval::DeltaUnit::Metres);
  ASSERT_EQ(exact.size(), 3u);
  EXPECT_EQ(exact[0], (std::pair<size_t, size_t>{2, 4}));
  EXPECT_EQ(exact[2], (std::pair<size_t, size_t>{6, 8}));
  const auto frames = eval::rpePairs(poses, 4, eval::DeltaUnit::Frames);
  ASSERT_EQ(frames.size(), 2u);
  EXPECT_EQ(frames[1], (std::pair<size_t, size_t>{4, 8}));
}

TEST(Rpe, RotationAnglesPast120DegreesKnownAnswers) {
  // Eigen's quaternion of such a rotation can have w < 0; the angle must still be theta, not
  // 360 - theta, for either direction of the axis.
  for (const double deg : {30.0, 150.0, 179.0}) {
    for (const Vec3& axis : {Vec3(0, 0, -1), Vec3(0, 0, 1), Vec3(Vec3(-1, -2, -2) / 3.0)}) {
      const Mat3 R = SO3::exp(axis * deg * M_PI / 180.0).matrix();
      EXPECT_NEAR(eval::rotationAngleFromQuaternion(R) * 180.0 / M_PI, deg, 1e-9)
          << deg << " deg about " << axis.transpose();
      EXPECT_NEAR(eval::rotationAngle(R) * 180.0 / M_PI, deg, 1e-6);
    }
  }
}

TEST(Segments, ScaledCopyHasZeroErrorAfterSim3) {
  // A 1.2 km drive; the estimate is the same drive at scale 0.3 in another world frame.
  io::Trajectory ref, est;
  for (int i = 0; i < 1200; ++i) {
    const double yaw = 0.002 * i;
    ref.poses.emplace_back(SO3::exp({0, yaw, 0}), Vec3(50 * std::sin(yaw), 0.1 * std::sin(0.05 * i), i));
    ref.frame_indices.push_back(i);
  }
  const SE3 T_other(SO3::exp({0.2, 0.4, -0.1}), Vec3(3, 4, 5));
  for (const auto& T : ref.poses) {
    SE3 e = T_other * T;
    e.translation() *= 0.3;
    est.poses.push_back(e);
  }
  est.frame_indices = ref.frame_indices;
  const auto e = run(est, ref, eval::AlignmentKind::Sim3, true, 1.0);
  EXPECT_NEAR(e.pair.alignment.scale, 1 / 0.3, 1e-9);
  EXPECT_LT(e.ate.max, 1e-8);
  ASSERT_TRUE(e.segments);
  EXPECT_GT(e.segments->count, 100u);
  EXPECT_LT(e.segments->translation_percent, 1e-7);
  EXPECT_LT(e.rpe->translation.max, 1e-8);
}

TEST(Segments, UnscaledStraightDriveHasKnownError) {
  // A straight drive in 1 m steps, estimated at scale 0.3 with rigid alignment only: each
  // segment starting at frame f with length L ends at f + L + 1 (the first pose *more* than L
  // metres on), so its translation error is 0.7 (L + 1) / L.
  io::Trajectory ref, est;
  const int n = 1200;
  for (int i = 0; i < n; ++i) {
    ref.poses.emplace_back(SO3(), Vec3(0, 0, i));
    est.poses.emplace_back(SO3(), Vec3(0, 0, 0.3 * i));
    ref.frame_indices.push_back(i);
  }
  est.frame_indices = ref.frame_indices;
  double sum = 0;
  size_t count = 0;
  for (int first = 0; first < n; first += 10)
    for (int L = 100; L <= 800; L += 100)
      if (first + L + 1 < n) {
        sum += 0.7 * (L + 1.0) / L;
        ++count;
      }
  const auto e = run(est, ref, eval::AlignmentKind::None, true);
  EXPECT_EQ(e.segments->count, count);
  EXPECT_EQ(e.segments->possible, count) << "every frame estimated: every segment counts";
  EXPECT_NEAR(e.segments->translation_percent, 100.0 * sum / double(count), 1e-9);
  EXPECT_NEAR(e.segments->rotation_deg_per_100m, 0.0, 1e-12);
}

TEST(Segments, ADriveShorterThanTheShortestSegmentHasNoScoreNotAPerfectOne) {
  // 50 poses 0.8 m apart (39 m): no 100 m segment, and no RPE pair 1000 frames apart.
  io::Trajectory ref, est;
  for (int i = 0; i < 50; ++i) {
    ref.poses.emplace_back(SO3::exp({0, 0.01 * i, 0}), Vec3(0.1 * std::sin(0.1 * i), 0, 0.8 * i));
    est.poses.push_back(ref.poses.back());
    ref.frame_indices.push_back(i);
  }
  est.frame_indices = ref.frame_indices;
  const auto e = run(est, ref, eval::AlignmentKind::Sim3, true, 1000.0);
  ASSERT_TRUE(e.segments && e.rpe);
  EXPECT_EQ(e.segments->count, 0u);
  EXPECT_EQ(e.segments->possible, 0u);
  EXPECT_TRUE(std::isnan(e.segments->translation_percent));
  EXPECT_TRUE(std::isnan(e.segments->rotation_deg_per_100m));
  EXPECT_TRUE(e.segments->per_length.empty());
  EXPECT_EQ(e.rpe->translation.count, 0u);
  EXPECT_TRUE(std::isnan(e.rpe->translation.rmse) && std::isnan(e.rpe->rotation_deg.max));
  const nlohmann::json j = nlohmann::json::parse(eval::toJson(e).dump());  // as a script reads it
  EXPECT_TRUE(j["segments"]["translation_percent"].is_null()) << j.dump();
  EXPECT_TRUE(j["rpe"]["translation_m"]["rmse"].is_null()) << j.dump();
  std::ostringstream table;
  eval::printTable(table, e);
  EXPECT_NE(table.str().find("KITTI segments  none"), std::string::npos) << table.str();
  EXPECT_NE(table.str().find("no pose pairs (delta 1000 frames)"), std::string::npos) << table.str();
}

// ---- the reference trajectories: numbers from tools/reference/eval_reference_values.txt ----

TEST(ReferenceData, KittiOrbSe3MatchesEvoAndDevkit) {  // case A, se3
  REQUIRE_DATA();
  const auto e = run(readData("trajectories/evo_KITTI_00_ORB.txt"), readData("kitti_gt/00.txt"),
                     eval::AlignmentKind::SE3, true);
  EXPECT_EQ(e.pair.association.size(), 4541u);
  expectRel(e.ate.rmse, 1.3034497145650565, "ate rmse");
  expectRel(e.ate.mean, 1.1569971285390057, "ate mean");
  expectRel(e.ate.median, 1.065624769555858, "ate median");
  expectRel(e.ate.max, 3.587949120678979, "ate max");
  EXPECT_EQ(e.segments->count, 3283u);
  EXPECT_EQ(e.segments->possible, 3283u);
  expectRel(e.segments->translation_percent, 0.6997286638583291, "t_err");
  expectRel(e.segments->rotation_deg_per_100m, 0.25333023483301037, "r_err");
  ASSERT_EQ(e.segments->per_length.size(), 8u);
  EXPECT_EQ(e.segments->per_length[0].count, 445u);
  expectRel(e.segments->per_length[0].translation_percent, 1.0090380946475632, "t_err 100");
  expectRel(e.segments->per_length[7].rotation_deg_per_100m, 0.100035439407089, "r_err 800");
}

TEST(ReferenceData, KittiOrbSim3MatchesEvoAndDevkit) {  // case A, sim3
  REQUIRE_DATA();
  const auto est = readData("trajectories/evo_KITTI_00_ORB.txt");
  const auto ref = readData("kitti_gt/00.txt");
  const auto e = run(est, ref, eval::AlignmentKind::Sim3, true, 1.0);
  expectRel(e.pair.alignment.scale, 1.0046980764526638, "scale");
  expectRel(e.ate.rmse, 0.9377090736114028, "ate rmse");
  expectRel(e.ate.median, 0.8446910134863775, "ate median");
  expectRel(e.ate.max, 2.6934998636133893, "ate max");
  expectRel(e.segments->translation_percent, 0.6277078582973652, "t_err");
  expectRel(e.segments->rotation_deg_per_100m, 0.25333023483301037, "r_err");
  expectRel(e.segments->per_length[3].translation_percent, 0.6338478830170048, "t_err 400");
  // RPE as evo: R^T inverses, angle from the quaternion.
  EXPECT_EQ(e.rpe->translation.count, 4540u);
  expectRel(e.rpe->translation.rmse, 0.027822453343561652, "rpe t rmse");
  expectRel(e.rpe->translation.mean, 0.018952973985336043, "rpe t mean");
  expectRel(e.rpe->translation.max, 0.3043998466117784, "rpe t max");
  expectRel(e.rpe->rotation_deg.rmse, 0.11497352089152521, "rpe r rmse");
  expectRel(e.rpe->rotation_deg.mean, 0.059583453985938666, "rpe r mean");
  expectRel(e.rpe->rotation_deg.median, 0.04107440667799128, "rpe r median");
  const auto m = run(est, ref, eval::AlignmentKind::Sim3, false, 100.0, eval::DeltaUnit::Metres);
  EXPECT_EQ(m.rpe->translation.count, 36u);
  expectRel(m.rpe->translation.rmse, 1.1071813998773115, "rpe 100m t rmse");
  expectRel(m.rpe->rotation_deg.mean, 0.6701713073625866, "rpe 100m r mean");
}

TEST(ReferenceData, TumDeskMatchesEvo) {  // case B
  REQUIRE_DATA();
  const auto est = readData("trajectories/evo_fr2_desk_ORB.txt");
  const auto ref = readData("trajectories/evo_fr2_desk_groundtruth.txt");
  const auto se3 = run(est, ref, eval::AlignmentKind::SE3, false, 1.0);
  EXPECT_EQ(se3.pair.association.size(), 2174u);
  expectRel(se3.ate.rmse, 0.008118977562044912, "ate rmse");
  expectRel(se3.ate.mean, 0.007491776870216138, "ate mean");
  expectRel(se3.ate.median, 0.0074146298293169075, "ate median");
  expectRel(se3.ate.max, 0.024299593694384707, "ate max");
  EXPECT_EQ(se3.rpe->translation.count, 2173u);
  expectRel(se3.rpe->translation.rmse, 0.003490321374787287, "rpe t rmse");
  expectRel(se3.rpe->rotation_deg.rmse, 0.28051922626732684, "rpe r rmse");
  expectRel(se3.rpe->rotation_deg.max, 1.259403502708014, "rpe r max");
  const auto sim3 = run(est, ref, eval::AlignmentKind::Sim3);
  expectRel(sim3.pair.alignment.scale, 0.9969698308032565, "scale");
  expectRel(sim3.ate.rmse, 0.006123163030157232, "sim3 ate rmse");
  const auto none = run(est, ref, eval::AlignmentKind::None);
  expectRel(none.ate.rmse, 3.17399354190223, "none ate rmse");
  expectRel(none.ate.max, 5.066735062280106, "none ate max");
}

TEST(ReferenceData, MonocularXyzKeyframesMatchEvo) {  // case C
  REQUIRE_DATA();
  const auto e = run(readData("trajectories/evo_freiburg1_xyz-ORB_kf_mono.txt"),
                     readData("trajectories/evo_freiburg1_xyz-groundtruth.txt"),
                     eval::AlignmentKind::Sim3, false, 1.0);
  EXPECT_EQ(e.pair.association.size(), 32u);
  expectRel(e.pair.alignment.scale, 1.1056223637370342, "scale");
  expectRel(e.ate.rmse, 0.009754581898685116, "ate rmse");
  expectRel(e.ate.median, 0.007909070259951356, "ate median");
  expectRel(e.rpe->translation.rmse, 0.013834917845974012, "rpe t rmse");
  expectRel(e.rpe->rotation_deg.mean, 0.7877250571083407, "rpe r mean");
}

TEST(ReferenceData, KittiOdomEval09Matches) {  // case D (kitti-index)
  REQUIRE_DATA();
  const auto e = run(readData("trajectories/kittiodomeval_example0_09.txt"),
                     readData("kitti_gt/09.txt"), eval::AlignmentKind::Sim3, true);
  EXPECT_EQ(e.pair.association.size(), 1589u);
  EXPECT_EQ(e.pair.association.method, "frame index");
  expectRel(e.pair.alignment.scale, 20.98505654270936, "scale");
  expectRel(e.ate.rmse, 8.386617408318923, "ate rmse");
  EXPECT_EQ(e.segments->count, 950u);
  expectRel(e.segments->translation_percent, 2.8841128183314737, "t_err");
  expectRel(e.segments->rotation_deg_per_100m, 0.24905618674610244, "r_err");
  expectRel(e.segments->per_length[0].translation_percent, 4.083580007044171, "t_err 100");
  expectRel(e.segments->per_length[7].translation_percent, 1.9099602050664966, "t_err 800");
}

TEST(ReferenceData, KittiOdomEval10Matches) {  // case E
  REQUIRE_DATA();
  const auto e = run(readData("trajectories/kittiodomeval_example0_10.txt"),
                     readData("kitti_gt/10.txt"), eval::AlignmentKind::Sim3, true);
  EXPECT_EQ(e.pair.association.size(), 1197u);
  expectRel(e.pair.alignment.scale, 22.177453376711306, "scale");
  expectRel(e.ate.rmse, 6.6301569260129805, "ate rmse");
  EXPECT_EQ(e.segments->count, 456u);
  expectRel(e.segments->translation_percent, 3.2978396156236616, "t_err");
  expectRel(e.segments->rotation_deg_per_100m, 0.304589951945314, "r_err");
  EXPECT_EQ(e.segments->per_length[7].count, 15u);
}

TEST(ReferenceData, CnnSvoKeyframesOnKitti00) {  // case F: TUM keyframes vs KITTI + times
  REQUIRE_DATA();
  const auto e = run(readData("trajectories/cnnsvo_kitti00_keyframes_tum.txt"),
                     readData("kitti_gt/00.txt", "kitti_gt/00_times.txt"),
                     eval::AlignmentKind::Sim3, true);
  EXPECT_EQ(e.pair.association.size(), 2126u);
  EXPECT_EQ(e.pair.association.method, "timestamp");
  expectRel(e.pair.alignment.scale, 1.02082293648012, "scale");
  expectRel(e.ate.rmse, 16.24153005284515, "ate rmse");
  expectRel(e.ate.max, 37.81525696012371, "ate max");
  EXPECT_EQ(e.segments->count, 750u);
  EXPECT_EQ(e.segments->possible, 3283u) << "KITTI 00's segments; the keyframes hold 750";
  std::ostringstream table;
  eval::printTable(table, e);
  EXPECT_NE(table.str().find("750 of the reference's 3283 segments"), std::string::npos) << table.str();
  expectRel(e.segments->translation_percent, 2.4607237964858433, "t_err");
  expectRel(e.segments->rotation_deg_per_100m, 0.9091633339386171, "r_err");
}

TEST(Statistics, MedianAndNearestRankPercentile) {
  EXPECT_EQ(median({}), 0.0);
  EXPECT_EQ(median({7.0}), 7.0);
  EXPECT_EQ(median({3.0, 1.0, 2.0}), 2.0);
  EXPECT_EQ(median({4.0, 1.0, 3.0, 2.0}), 2.5);  // the mean of the two middle values
  EXPECT_EQ(median({5.0, 5.0, 1.0, 9.0}), 5.0);
  std::vector<double> v;
  for (int i = 20; i >= 1; --i) v.push_back(i);
  EXPECT_EQ(percentile(v, 95), 19.0);  // rank ceil(0.95 * 20) = 19
  EXPECT_EQ(percentile(v, 100), 20.0);
  EXPECT_EQ(percentile(v, 1), 1.0);
  EXPECT_EQ(percentile({}, 50), 0.0);
}

TEST(ErrorPlot, DistanceAlongPathSumsTheStepsBetweenCameraCentres) {
  const std::vector<SE3> poses{SE3(SO3(), Vec3(0, 0, 0)), SE3(SO3(), Vec3(3, 4, 0)),
                               SE3(SO3::exp(Vec3(0, 1, 0)), Vec3(3, 4, 2)), SE3(SO3(), Vec3(3, 4, 2))};
  const std::vector<double> d = eval::distanceAlongPath(poses);
  ASSERT_EQ(d.size(), 4u);
  EXPECT_DOUBLE_EQ(d[0], 0.0);
  EXPECT_DOUBLE_EQ(d[1], 5.0);
  EXPECT_DOUBLE_EQ(d[2], 7.0);
  EXPECT_DOUBLE_EQ(d[3], 7.0) << "a rotation in place travels no distance";
}

TEST(ErrorPlot, ASpikeIsDrawnAtItsDistanceAndHeightAndTheLegendLeavesItVisible) {
  // 0..100 m with zero error except 1 m at some distances: the curve's highest pixel near each
  // spike lies where the axes put (distance, 1 m). With spikes under both top corners (8 and
  // 92 m) the legend must stand in one of them: the y axis leaves the legend's depth free above
  // the highest error, so it hides neither spike (with the axis at 1.1 x the maximum it hid the
  // tip of one, the bottom corners hiding more of the zero line).
  test::TempDir dir;
  const std::string png = (dir.path() / "errors.png").string();
  for (const std::vector<int>& spikes : {std::vector<int>{10}, std::vector<int>{95}, std::vector<int>{8, 92}}) {
    SCOPED_TRACE("spikes from " + std::to_string(spikes.front()) + " m");
    eval::ErrorCurve c{"estimate", {}, {}, 200, 90, 20};
    for (int i = 0; i <= 100; ++i) {
      c.distance_m.push_back(i);
      c.error_m.push_back(std::find(spikes.begin(), spikes.end(), i) != spikes.end() ? 1.0 : 0.0);
    }
    eval::plotErrorAlongPath(png, {c}, "spike");
    const cv::Mat img = cv::imread(png);
    ASSERT_FALSE(img.empty());
    // The frame: 90 px left, 30 right, 60 top, 70 bottom of 1000x480; the y axis leaves the
    // legend's depth and 8 px free above the maximum.
    const double box_h = 480 - 130, free_top = eval::legendDepth(1) + 8;
    ASSERT_GT(free_top, 0.1 * box_h) << "the 10 % minimum would decide instead";
    for (const int spike_m : spikes) {
      const double x_expected = 90 + (1000 - 120) * spike_m / 100.0, y_expected = 60 + free_top;
      int top_y = img.rows, top_x = -1;
      for (int y = 0; y < img.rows; ++y)
        for (int x = int(x_expected) - 40; x < int(x_expected) + 40 && x < img.cols; ++x) {
          const auto p = img.at<cv::Vec3b>(y, x);
          if (int(p[0]) - int(p[2]) > 80 && y < top_y) {
            top_y = y;
            top_x = x;
          }
        }
      EXPECT_NEAR(top_x, x_expected, 3) << "spike at " << spike_m << " m";
      EXPECT_NEAR(top_y, y_expected, 3) << "spike at " << spike_m << " m";
    }
  }
}

TEST(ErrorPlot, AGapInTheDataBreaksTheLineInsteadOfDrawingARamp) {
  // An estimate of every second along 0..89 m against a reference without poses from 41 to 59 s
  // (a motion-capture gap): errors 0.2 m before the gap, 0.8 m after. Nothing is drawn between 40
  // and 60 m, where a joined line would cross 0.5 m at 50 m; the runs on either side are drawn.
  // (The median, 0.2 m, is a dashed line below.)
  io::Trajectory est, ref;
  for (int i = 0; i <= 89; ++i) {
    est.poses.push_back(SE3(SO3(), Vec3(i, i <= 40 ? 0.2 : 0.8, 0)));
    est.times.push_back(i);
    if (i <= 40 || i >= 60) {
      ref.poses.push_back(SE3(SO3(), Vec3(i, 0, 0)));
      ref.times.push_back(i);
    }
  }
  const eval::AlignedPair pair = eval::associateAndAlign(est, ref, 0.01, eval::AlignmentKind::None);
  const eval::ErrorCurve c = eval::errorCurve(pair, "estimate", 200, 90, 20);
  ASSERT_EQ(c.breaks, std::vector<size_t>{41}) << "one break, before the first pair after the gap";
  test::TempDir dir;
  const std::string png = (dir.path() / "gap.png").string();
  eval::plotErrorAlongPath(png, {c}, "gap");
  const cv::Mat img = cv::imread(png);
  ASSERT_FALSE(img.empty());
  const double box_h = 480 - 130, free_top = eval::legendDepth(1) + 8;
  const double y_max = 0.8 * box_h / (box_h - free_top);
  const auto px = [&](double d_m) { return int(std::lround(90 + (1000 - 120) * d_m / 89.0)); };
  const auto py = [&](double e_m) { return int(std::lround(60 + box_h * (1 - e_m / y_max))); };
  const auto curveBetween = [&](int x, int y0, int y1) {
    for (int y = y0; y <= y1; ++y) {
      const auto p = img.at<cv::Vec3b>(y, x);
      if (int(p[0]) - int(p[2]) > 80) return true;
    }
    return false;
  };
  EXPECT_FALSE(curveBetween(px(50), py(0.7), py(0.3))) << "a ramp drawn across the gap";
  EXPECT_TRUE(curveBetween(px(20), py(0.2) - 2, py(0.2) + 2));
  EXPECT_TRUE(curveBetween(px(75), py(0.8) - 2, py(0.8) + 2));
}

TEST(ErrorPlot, UnevenlySpacedKeyframesAgainstADenseReferenceHaveNoGap) {
  // Keyframes 1, 2, 4 and 30 frames apart (a stop, then a fast stretch) against a reference of
  // every frame: every keyframe has its partner, so nothing is missing and the line is whole; a
  // dense estimate against a sparse reference likewise. Where the sparse side skips three poses
  // or more, they found no partner: a gap.
  io::Trajectory keyframes, frames;
  for (int i = 0; i <= 120; ++i) {
    frames.poses.push_back(SE3(SO3(), Vec3(i < 60 ? 0.01 * i : i - 59.4, 0, 0)));
    frames.times.push_back(0.1 * i);
  }
  for (const int i : {0, 1, 3, 7, 37, 67, 97, 120}) {
    keyframes.poses.push_back(frames.poses[size_t(i)]);
    keyframes.times.push_back(frames.times[size_t(i)]);
  }
  EXPECT_TRUE(eval::associationGaps(eval::associateAndAlign(keyframes, frames, 0.01, eval::AlignmentKind::None).association).empty());
  EXPECT_TRUE(eval::associationGaps(eval::associateAndAlign(frames, keyframes, 0.01, eval::AlignmentKind::None).association).empty());
  eval::Association a;
  a.est = {0, 1, 2, 6, 7, 9};  // poses 3-5 of the sparse estimate found no partner; 8 alone did not
  a.ref = {0, 4, 8, 12, 16, 20};
  EXPECT_EQ(eval::associationGaps(a), std::vector<size_t>{3}) << "three missing break, one does not";
}

TEST(TopView, AnEstimateOnTheSamePathAsAnotherStaysVisible) {
  // Two estimates along the very same path (as two priors' runs that agree to the pixel): the
  // one drawn later is narrower, so the earlier one's colour still shows at its edges, and the
  // reference's at the edges of both.
  test::TempDir dir;
  const std::string png = (dir.path() / "top.png").string();
  eval::PlotSeries ref{"reference", {}, 0, 0, 0}, first{"cnn prior", {}, 0, 0, 255}, second{"svo prior", {}, 255, 0, 0};
  for (int i = 0; i <= 100; ++i) {
    const Vec3 p(i, 0, 0.002 * i * i);
    ref.positions.push_back(p);
    first.positions.push_back(p);
    second.positions.push_back(p);
  }
  eval::plotTopView(png, {ref, first, second}, "same path");
  const cv::Mat img = cv::imread(png);
  ASSERT_FALSE(img.empty());
  int reds = 0, blues = 0, blacks = 0;
  for (int y = 0; y < img.rows; ++y)
    for (int x = 0; x < img.cols; ++x) {
      const auto p = img.at<cv::Vec3b>(y, x);
      reds += p[2] > 200 && p[0] < 60 && p[1] < 60;
      blues += p[0] > 200 && p[2] < 60 && p[1] < 60;
      blacks += p[0] < 30 && p[1] < 30 && p[2] < 30;
    }
  EXPECT_GT(reds, 200) << "the first estimate hidden under the second";
  EXPECT_GT(blues, 200);
  EXPECT_GT(blacks, 200);
}

TEST(ConvergencePlot, TheOutcomePanelStacksEachPriorsSharesOfAllSeeds) {
  // Two priors with known outcome shares: in each stacked bar (the tallest columns of outcome
  // colours: the bar spans 0-100 % of the seeds) every colour takes its share of the height.
  test::TempDir dir;
  const std::string png = (dir.path() / "convergence.png").string();
  eval::ConvergencePlotSeries a, b;
  a.label = "A";
  b.label = "B";
  for (auto* s : {&a, &b}) {
    s->converged_share = {0.5, 0.2, 0.1};
    s->error = {0.1, 0.05, 0.02, 0.01};
    s->sigma = {0.2, 0.1, 0.05, 0.02};
    s->seeds_at = {10, 9, 8, 7};
  }
  a.accurate_share = 0.5, a.middle_share = 0.2, a.wrong_share = 0.1;  // 0.2 not converged
  b.accurate_share = 0.25, b.middle_share = 0, b.wrong_share = 0.25;  // 0.5 not converged
  eval::plotConvergence(png, {a, b}, "title", "subtitle");
  const cv::Mat img = cv::imread(png);
  ASSERT_FALSE(img.empty());
  using C = eval::OutcomeColours;
  const unsigned char* colours[] = {C::accurate, C::middle, C::wrong, C::unconverged};
  const auto colourAt = [&](int y, int x) {
    const auto p = img.at<cv::Vec3b>(y, x);
    for (int i = 0; i < 4; ++i)
      if (p[0] == colours[i][0] && p[1] == colours[i][1] && p[2] == colours[i][2]) return i;
    return -1;
  };
  std::vector<int> column_total(size_t(img.cols), 0);
  for (int x = 0; x < img.cols; ++x)
    for (int y = 0; y < img.rows; ++y) column_total[size_t(x)] += colourAt(y, x) >= 0;
  const int height = *std::max_element(column_total.begin(), column_total.end());
  ASSERT_GT(height, 200);
  std::vector<int> bar_columns;  // the middle column of each run of full-height columns
  for (int x = 0; x < img.cols;) {
    if (column_total[size_t(x)] < height - 1) {
      ++x;
      continue;
    }
    const int first = x;
    while (x < img.cols && column_total[size_t(x)] >= height - 1) ++x;
    bar_columns.push_back((first + x - 1) / 2);
  }
  ASSERT_EQ(bar_columns.size(), 2u) << "one stacked bar per prior";
  const double expected[2][4] = {{0.5, 0.2, 0.1, 0.2}, {0.25, 0, 0.25, 0.5}};
  for (int bar = 0; bar < 2; ++bar) {
    int count[4] = {0, 0, 0, 0};
    for (int y = 0; y < img.rows; ++y)
      if (const int c = colourAt(y, bar_columns[size_t(bar)]); c >= 0) ++count[c];
    for (int i = 0; i < 4; ++i)
      EXPECT_NEAR(double(count[i]) / height, expected[bar][i], 2.0 / height) << "bar " << bar << ", colour " << i;
  }
  // Shares that cannot be are refused, naming the file.
  eval::ConvergencePlotSeries over = a;
  over.wrong_share = 0.4;  // 0.5 + 0.2 + 0.4 > 1
  EXPECT_THROW(eval::plotConvergence(png, {over}, "t"), InputError);
  eval::ConvergencePlotSeries nan = a;
  nan.accurate_share = std::nan("");
  EXPECT_THROW(eval::plotConvergence(png, {nan}, "t"), InputError);
}

TEST(ErrorPlot, BadCurvesAreInputErrorsNamingTheFile) {
  test::TempDir dir;
  const std::string png = (dir.path() / "errors.png").string();
  const auto message = [&](const std::vector<eval::ErrorCurve>& curves) {
    try {
      eval::plotErrorAlongPath(png, curves, "bad");
    } catch (const InputError& e) {
      return std::string(e.what());
    }
    return std::string("no error");
  };
  EXPECT_NE(message({}).find(png), std::string::npos);
  EXPECT_NE(message({{"a", {0, 1}, {0.1}, 0, 0, 0}}).find("as many distances as errors"), std::string::npos);
  EXPECT_NE(message({{"a", {0, 1}, {0.1, NAN}, 0, 0, 0}}).find("value 1"), std::string::npos);
  EXPECT_NE(message({{"a", {}, {}, 0, 0, 0}}).find("at least one error"), std::string::npos);
  EXPECT_FALSE(fs::exists(png)) << "nothing written for bad input";
  EXPECT_NE(message({{"a", {0}, {0.1}, 0, 0, 0}}).find("no error"), std::string::npos);
  EXPECT_THROW(eval::plotErrorAlongPath((dir.path() / "missing" / "e.png").string(),
                                        {{"a", {0}, {0.1}, 0, 0, 0}}, "t"),
               InputError);
}
