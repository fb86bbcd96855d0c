// The command-line programs as a user runs them: cnnsvo-eval's JSON, table, plot and its
// one-line errors with non-zero exit; the main program's built-in evaluation, synchronous and
// threaded, and its network backend.
#include <gtest/gtest.h>

#include <algorithm>
#include <chrono>
#include <csignal>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <map>
#include <optional>
#include <thread>
#include <utility>
#include <vector>
#include <nlohmann/json.hpp>
#include <functional>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "../apps/interrupt.hpp"
#include "cnnsvo/io/depth_map_io.hpp"
#include "run_command.hpp"
#include "temp_dir.hpp"

using json = nlohmann::json;
namespace fs = std::filesystem;

namespace {
using cnnsvo::test::countLines;
using cnnsvo::test::runCommand;
using Result = cnnsvo::test::CommandResult;

const fs::path kBin = CNNSVO_BIN_DIR;
const fs::path kData = CNNSVO_DATA_DIR;

std::string readText(const fs::path& path) {
  std::ifstream in(path);
  return {std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>()};
}

class Apps : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = cnnsvo::test::uniqueTempPath(
        "apps_" + std::string(::testing::UnitTest::GetInstance()->current_test_info()->name()));
    fs::remove_all(dir_);
    fs::create_directories(dir_);
  }
  void TearDown() override { fs::remove_all(dir_); }
  Result eval(const std::string& args) {
    return runCommand((kBin / "cnnsvo-eval").string() + " " + args, dir_);
  }
  fs::path write(const std::string& name, const std::string& content) {
    std::ofstream(dir_ / name) << content;
    return dir_ / name;
  }
  // A drive written by cnnsvo-synth into dir_/drive with the given options; its folder.
  fs::path synthDrive(const std::string& args, const std::string& name = "drive") {
    const fs::path seq = dir_ / name;
    const auto synth = runCommand((kBin / "cnnsvo-synth").string() + " --out " + seq.string() + " " + args, dir_);
    EXPECT_EQ(synth.exit_code, 0) << synth.err;
    return seq;
  }
  // Runs `command` in the background and sends it SIGINT once its stderr shows `marker` (a
  // progress line, a finished run): a Ctrl-C at a known point of the run, not after a fixed
  // time that a busy machine may spend before the first frame. The result's err is the
  // command's stderr; its exit code the command's.
  Result interruptOnceStderrShows(const std::string& command, const std::string& marker) {
    const fs::path err = dir_ / "interrupted_stderr.txt";
    const fs::path script = write("interrupt.sh",
        command + " 2>" + err.string() + " &\n"
        "pid=$!\n"
        "n=0\n"
        "until grep -qF '" + marker + "' " + err.string() + " 2>/dev/null; do\n"
        "  kill -0 $pid 2>/dev/null || break\n"
        "  n=$((n + 1)); [ $n -gt 2400 ] && break\n"  // two minutes
        "  sleep 0.05\n"
        "done\n"
        "kill -INT $pid\n"
        // A run that does not stop within a minute is killed (status 137): the test fails, not hangs.
        "( sleep 60; kill -KILL $pid ) >/dev/null 2>&1 &\n"
        "watchdog=$!\n"
        "wait $pid\n"
        "status=$?\n"
        "kill $watchdog 2>/dev/null\n"
        "exit $status\n");
    Result r = runCommand("sh " + script.string(), dir_);
    r.err = readText(err);
    return r;
  }
  fs::path dir_;
};

const std::string kIdentityKitti = "1 0 0 0 0 1 0 0 0 0 1 0\n";

}  // namespace

namespace {
// Pixels of a PNG whose BGR colour passes `is`: the crosses' colours in the plots.
int pixelsWhere(const fs::path& png, const std::function<bool(const cv::Vec3b&)>& is) {
  const cv::Mat img = cv::imread(png.string());
  int n = 0;
  for (int y = 0; y < img.rows; ++y)
    for (int x = 0; x < img.cols; ++x) n += is(img.at<cv::Vec3b>(y, x));
  return n;
}
// The lost frames' red (BGR 40, 40, 220; cnnsvo's plots have no other red) and the faulted
// frames' amber (BGR 0, 170, 255; strict enough to leave out the suite's CNN orange, BGR 20, 90,
// 200, and its anti-aliased edges).
int redPixels(const fs::path& png) {
  return pixelsWhere(png, [](const cv::Vec3b& p) { return p[2] > 150 && p[1] < 110 && p[0] < 110; });
}
int amberPixels(const fs::path& png) {
  return pixelsWhere(png, [](const cv::Vec3b& p) { return p[2] > 230 && p[1] > 140 && p[1] < 200 && p[0] < 40; });
}
}  // namespace

TEST_F(Apps, EvalJsonOnStdoutTableOnStderr) {
  if (!fs::exists(kData / "trajectories")) GTEST_SKIP() << "reference data not found at " << kData;
  const auto r = eval((kData / "trajectories/kittiodomeval_example0_09.txt").string() + " " +
                      (kData / "kitti_gt/09.txt").string() +
                      " --align sim3 --kitti-segments --rpe-delta 1 --json");
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const json j = json::parse(r.out);  // stdout must be exactly one JSON object
  for (const char* key : {"ate_rmse", "ate_mean", "ate_median", "ate_max", "scale", "rpe", "segments"})
    EXPECT_TRUE(j.contains(key)) << key;
  EXPECT_NEAR(j["ate_rmse"].get<double>(), 8.386617408318923, 1e-5);
  EXPECT_NEAR(j["scale"].get<double>(), 20.98505654270936, 1e-4);
  EXPECT_NEAR(j["segments"]["translation_percent"].get<double>(), 2.8841128183314737, 1e-5);
  EXPECT_EQ(j["segments"]["per_length"].size(), 8u);
  EXPECT_NE(r.err.find("KITTI segments"), std::string::npos) << "table belongs on stderr";
  // A plot in a folder that does not exist is refused before any work.
  const std::string args = (kData / "trajectories/kittiodomeval_example0_09.txt").string() + " " +
                           (kData / "kitti_gt/09.txt").string() + " --json --plot ";
  const auto nowhere = eval(args + (dir_ / "no_such_folder" / "top.png").string());
  EXPECT_EQ(nowhere.exit_code, 2) << nowhere.err;
  EXPECT_NE(nowhere.err.find("--plot: " + (dir_ / "no_such_folder" / "top.png").string()), std::string::npos) << nowhere.err;
  EXPECT_EQ(nowhere.out, "");
  // A plot whose write fails all the same is an error, and the figures computed before it stay
  // on stdout. Files are limited to 16 blocks (8 or 16 KiB: sh's block is 512 bytes, bash's
  // 1024): the PNG is about 117 KB, while the stderr file the table goes to stays within it.
  const auto unplotted = runCommand("trap '' XFSZ; ulimit -f 16; " + (kBin / "cnnsvo-eval").string() + " " + args +
                                        (dir_ / "top.png").string(), dir_);
  EXPECT_EQ(unplotted.exit_code, 2) << unplotted.err;
  EXPECT_NE(unplotted.err.find("top.png"), std::string::npos) << unplotted.err;
  EXPECT_NEAR(json::parse(unplotted.out)["ate_rmse"].get<double>(), 8.386617408318923, 1e-5);
}

TEST_F(Apps, EvalPlotIsAPngTopView) {
  if (!fs::exists(kData / "trajectories")) GTEST_SKIP() << "reference data not found at " << kData;
  const fs::path png = dir_ / "traj.png";
  const fs::path errors_png = dir_ / "errors.png";
  const auto r = eval((kData / "trajectories/evo_KITTI_00_ORB.txt").string() + " " +
                      (kData / "kitti_gt/00.txt").string() + " --plot " + png.string() +
                      " --error-plot " + errors_png.string());
  ASSERT_EQ(r.exit_code, 0) << r.err;
  EXPECT_NE(r.out.find("ATE [m]"), std::string::npos);
  EXPECT_NE(r.out.find("error plot written to"), std::string::npos);
  const cv::Mat errors = cv::imread(errors_png.string());
  ASSERT_FALSE(errors.empty());
  EXPECT_EQ(errors.cols, 1000);
  const cv::Mat img = cv::imread(png.string());
  ASSERT_FALSE(img.empty());
  EXPECT_EQ(img.cols, 1000);
  // The trajectories are drawn: plenty of non-white, non-grey (coloured) pixels.
  int coloured = 0;
  for (int y = 0; y < img.rows; ++y)
    for (int x = 0; x < img.cols; ++x) {
      const auto p = img.at<cv::Vec3b>(y, x);
      coloured += std::abs(int(p[0]) - int(p[2])) > 80;
    }
  EXPECT_GT(coloured, 2000);
}

TEST_F(Apps, EvalMalformedLineIsOneLineErrorWithFileAndLine) {
  const auto est = write("est.txt", kIdentityKitti + kIdentityKitti + "1 0 0 x 0 1 0 0 0 0 1 0\n");
  const auto ref = write("ref.txt", kIdentityKitti + kIdentityKitti + kIdentityKitti);
  const auto r = eval(est.string() + " " + ref.string());
  EXPECT_NE(r.exit_code, 0);
  EXPECT_EQ(countLines(r.err), 1) << r.err;
  EXPECT_NE(r.err.find(est.string() + ":3"), std::string::npos) << r.err;
  EXPECT_NE(r.err.find("'x'"), std::string::npos) << r.err;
}

TEST_F(Apps, EvalBadInputsFailCleanly) {
  const auto good = write("good.txt", kIdentityKitti + kIdentityKitti + kIdentityKitti);
  struct Case { std::string name, content, expect; };
  const std::vector<Case> cases = {
      {"columns.txt", "1 0 0 0 0 1 0 0 0 0 1\n", "found 11"},
      {"nan.txt", "0 nan 0 0 0 0 0 1\n1 0 0 0 0 0 0 1\n2 0 0 0 0 0 0 1\n", "finite"},
      {"empty.txt", "", "empty"},
      {"rotation.txt", "2 0 0 0 0 2 0 0 0 0 2 0\n", "rotation"},
  };
  for (const auto& c : cases) {
    const auto path = write(c.name, c.content);
    const auto r = eval(path.string() + " " + good.string());
    EXPECT_NE(r.exit_code, 0) << c.name;
    EXPECT_EQ(countLines(r.err), 1) << c.name << ": " << r.err;
    EXPECT_NE(r.err.find(path.string()), std::string::npos) << c.name << ": " << r.err;
    EXPECT_NE(r.err.find(c.expect), std::string::npos) << c.name << ": " << r.err;
  }
  const auto missing = eval((dir_ / "nope.txt").string() + " " + good.string());
  EXPECT_NE(missing.exit_code, 0);
  EXPECT_NE(missing.err.find("nope.txt"), std::string::npos) << missing.err;
}

TEST_F(Apps, EvalWarnsWhenTheEstimateStopsBeforeTheReference) {
  // Plain KITTI files pair line by line: the first 300 poses of sequence 00 against all 4541
  // once scored ATE 0 without a word, a run that stopped early passing for a perfect one.
  const std::string gt = (kData / "kitti_gt" / "00.txt").string();
  std::ifstream in(gt);
  std::string line, head;
  for (int i = 0; i < 300 && std::getline(in, line); ++i) head += line + "\n";
  const fs::path first = write("first300.txt", head);
  const auto r = eval(first.string() + " " + gt + " --align se3");
  EXPECT_EQ(r.exit_code, 0) << r.err;
  EXPECT_NE(r.err.find("warning: " + first.string() + " ends at frame 299, " + gt +
                       " at frame 4540: the frames after 299 are not scored"), std::string::npos) << r.err;
  const auto whole = eval(gt + " " + gt + " --align se3");
  EXPECT_EQ(whole.err.find("warning"), std::string::npos) << whole.err;
  // A complete keyframe file (kitti-index, one pose in five frames, the last keyframe before the
  // last frame) is no early stop.
  std::ifstream again(gt);
  std::string keyframes;
  for (int i = 0; std::getline(again, line); ++i)
    if (i % 5 == 0 && i < 4538) keyframes += std::to_string(i) + " " + line + "\n";
  const auto kf = eval(write("keyframes.txt", keyframes).string() + " " + gt + " --align se3");
  EXPECT_EQ(kf.exit_code, 0) << kf.err;
  EXPECT_EQ(kf.err.find("warning"), std::string::npos) << kf.err;
  // A times file for a trajectory with its own times is refused, not applied.
  const fs::path tum = write("own.tum", "5.0 0 0 0 0 0 0 1\n5.1 1 0 0 0 0 0 1\n5.2 2 1 0 0 0 0 1\n");
  const fs::path times = write("times.txt", "0.0\n0.1\n0.2\n");
  const auto stamped = eval(tum.string() + " " + tum.string() + " --ref-times " + times.string());
  EXPECT_EQ(stamped.exit_code, 2) << stamped.err;
  EXPECT_EQ(countLines(stamped.err), 1) << stamped.err;
  EXPECT_NE(stamped.err.find(times.string() + ": times file: expected none for " + tum.string()), std::string::npos)
      << stamped.err;
}

TEST_F(Apps, EvalNoOverlappingTimestampsIsAnError) {
  const auto est = write("est_tum.txt", "100 0 0 0 0 0 0 1\n101 1 0 0 0 0 0 1\n102 2 1 0 0 0 0 1\n");
  const auto ref = write("ref_tum.txt", "0 0 0 0 0 0 0 1\n1 1 0 0 0 0 0 1\n2 2 1 0 0 0 0 1\n");
  const auto r = eval(est.string() + " " + ref.string());
  EXPECT_NE(r.exit_code, 0);
  EXPECT_EQ(countLines(r.err), 1) << r.err;
  EXPECT_NE(r.err.find("overlap"), std::string::npos) << r.err;
}

TEST_F(Apps, EvalCollinearTrajectoryCannotBeAligned) {
  const auto est = write("line.txt", "0 0 0 0 0 0 0 1\n1 1 0 0 0 0 0 1\n2 2 0 0 0 0 0 1\n3 3 0 0 0 0 0 1\n");
  const auto r = eval(est.string() + " " + est.string() + " --align sim3");
  EXPECT_NE(r.exit_code, 0);
  EXPECT_NE(r.err.find("collinear"), std::string::npos) << r.err;
  // Without alignment the same files evaluate to zero error.
  const auto none = eval(est.string() + " " + est.string() + " --align none --json");
  ASSERT_EQ(none.exit_code, 0) << none.err;
  EXPECT_EQ(json::parse(none.out)["ate_max"].get<double>(), 0.0);
}

TEST_F(Apps, MainProgramRunsTheVoOnTheBuiltInDriveAndCachesIt) {
  // 40 frames at 10 m/s (39 m), full KITTI size: the monocular VO with the simulated network
  // as the depth prior, synchronous so that the bounds below do not depend on thread timing.
  const std::string cmd = (kBin / "cnnsvo").string() + " --cache-dir " + (dir_ / "cache").string() +
                          " --builtin-frames 40 --sync --out " + (dir_ / "out").string();
  const auto r = runCommand(cmd, dir_);
  ASSERT_EQ(r.exit_code, 0) << r.err;
  EXPECT_NE(r.out.find("synchronous"), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("built-in synthetic drive"), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("not a network"), std::string::npos) << "the prior is labelled";
  EXPECT_NE(r.out.find("every frame tracked"), std::string::npos) << r.out;
  for (const char* f : {"keyframes_tum.txt", "keyframes_kitti.txt", "frames_tum.txt", "frames_kitti.txt",
                        "map.ply", "log.json", "summary.json", "trajectory.png", "errors.png"})
    EXPECT_TRUE(fs::exists(dir_ / "out" / f)) << f;
  std::ifstream in(dir_ / "out" / "summary.json");
  const json summary = json::parse(in);
  EXPECT_EQ(summary["depth_prior"], "simulated");
  EXPECT_TRUE(summary["depth_from_ground_truth"].get<bool>());
  // The map takes about the simulated network's scale (8 % too large): Sim3 finds about 0.93.
  EXPECT_NEAR(summary["scale"].get<double>(), 0.93, 0.04);
  EXPECT_LT(summary["keyframe_ate_rmse"].get<double>(), 0.1) << "under 0.25 % of the 39 m path";
  EXPECT_EQ(summary["tracking_losses"].get<int>(), 0);
  EXPECT_EQ(redPixels(dir_ / "out" / "trajectory.png"), 0) << "no lost frame, no cross and no legend entry";
  std::ifstream log_in(dir_ / "out" / "log.json");
  const json log = json::parse(log_in);
  EXPECT_EQ(log["frames"].get<int>(), 40);
  EXPECT_GT(log["map_points"].get<int>(), 500);
  // Synchronous: every keyframe gets its depth map, so every seed but those on a pixel without
  // depth takes the CNN prior, and the two counts make up the seeds created.
  EXPECT_GT(log["seeds_with_depth_prior"].get<int>(), 0);
  EXPECT_EQ(log["seeds_with_depth_prior"].get<int>() + log["seeds_without_depth_prior"].get<int>(),
            log["seeds_created"].get<int>());
  // frames_kitti.txt has one line per input frame.
  std::ifstream frames(dir_ / "out" / "frames_kitti.txt");
  int lines = 0;
  for (std::string line; std::getline(frames, line);) lines += !line.empty();
  EXPECT_EQ(lines, 40);
  // The written keyframes evaluate to the same ATE through cnnsvo-eval.
  const auto drive = *fs::directory_iterator(dir_ / "cache");
  const auto again = eval((dir_ / "out" / "keyframes_tum.txt").string() + " " +
                          (drive.path() / "poses.txt").string() + " --ref-times " +
                          (drive.path() / "times.txt").string() + " --align sim3 --json");
  ASSERT_EQ(again.exit_code, 0) << again.err;
  EXPECT_NEAR(json::parse(again.out)["ate_rmse"].get<double>(),
              summary["keyframe_ate_rmse"].get<double>(), 1e-6);
  // Without scale correction (SE3) the network's 8 % scale error shows: a Sim3 fit can only do
  // better than an SE3 one, and here by far; cnnsvo-eval agrees.
  const auto metric = eval((dir_ / "out" / "keyframes_tum.txt").string() + " " + (drive.path() / "poses.txt").string() +
                           " --ref-times " + (drive.path() / "times.txt").string() + " --align se3 --json");
  ASSERT_EQ(metric.exit_code, 0) << metric.err;
  const double se3 = summary["keyframe_ate_rmse_se3"].get<double>();
  EXPECT_NEAR(json::parse(metric.out)["ate_rmse"].get<double>(), se3, 1e-6);
  EXPECT_GT(se3, 5 * summary["keyframe_ate_rmse"].get<double>());
  EXPECT_NE(r.out.find("without scale correction (SE3) "), std::string::npos) << r.out;
  // Second run: the cached drive is used as it is (no rendering, same files), and the
  // synchronous mode repeats the first run bit for bit.
  const auto stamp = fs::last_write_time(drive.path() / "image_0" / "000000.png");
  const std::string first_keyframes = readText(dir_ / "out" / "keyframes_tum.txt");
  const auto second = runCommand(cmd, dir_);
  ASSERT_EQ(second.exit_code, 0) << second.err;
  EXPECT_EQ(second.err.find("rendering"), std::string::npos) << second.err;
  EXPECT_EQ(fs::last_write_time(drive.path() / "image_0" / "000000.png"), stamp);
  EXPECT_EQ(readText(dir_ / "out" / "keyframes_tum.txt"), first_keyframes);
}

TEST_F(Apps, MainProgramThreadedByDefault) {
  // The same drive through the three threads: tracking never waits for the network except for
  // the first map, so how many depth maps arrive late depends on the machine; what must hold is
  // that every keyframe is seeded and the run completes with its outputs.
  const std::string cmd = (kBin / "cnnsvo").string() + " --cache-dir " + (dir_ / "cache").string() +
                          " --builtin-frames 40 --out " + (dir_ / "out").string();
  const auto r = runCommand(cmd, dir_);
  ASSERT_EQ(r.exit_code, 0) << r.err;
  EXPECT_NE(r.out.find("threaded"), std::string::npos) << r.out;
  std::ifstream log_in(dir_ / "out" / "log.json");
  const json log = json::parse(log_in);
  EXPECT_EQ(log["mode"], "threaded");
  EXPECT_EQ(log["frames"].get<int>(), 40);
  EXPECT_EQ(log["depth"]["keyframes_seeded"].get<int>(), log["keyframes"].get<int>())
      << "every keyframe got its seeds (with depth, or the SVO prior when skipped)";
  EXPECT_GE(log["depth"]["maps_applied"].get<int>(), 2) << "the first map's keyframes waited for theirs";
  EXPECT_EQ(log["depth"]["maps_applied"].get<int>() + log["depth"]["requests_skipped"].get<int>() +
                log["depth"]["failures"].get<int>(),
            log["keyframes"].get<int>())
      << "a keyframe is seeded from its depth map unless its request was skipped or failed";
  EXPECT_GE(log["timings_ms"]["depth_prior_calls"].get<int>(), 2);
  EXPECT_GT(log["map_points"].get<int>(), 300);
  std::ifstream in(dir_ / "out" / "summary.json");
  const json summary = json::parse(in);
  EXPECT_LE(summary["tracking_losses"].get<int>(), 8);
  ASSERT_TRUE(summary.contains("keyframe_ate_rmse")) << "the built-in drive has ground truth";
  // measured 0.0125-0.016 m on 2 cores
  EXPECT_LT(summary["keyframe_ate_rmse"].get<double>(), 0.4) << "under 1 % of the 39 m path";
}

TEST_F(Apps, ABoundedMapsRunWritesEveryKeyframeAndScoresThemAll) {
  // A map of 5 keyframes: the trajectory and its score once held those 5 alone (the last half
  // second of the drive, a Sim3 fit of a few millimetres whatever the drift before). Every
  // keyframe is written, the first frame's first, and scored.
  const fs::path seq = synthDrive("--frames 30");
  ASSERT_FALSE(HasFailure());
  const fs::path config = write("small_map.yaml", "max_n_kfs: 5\n");
  const fs::path out = dir_ / "out";
  const auto r = runCommand((kBin / "cnnsvo").string() + " " + seq.string() + " --depth gt --sync --config " +
                                config.string() + " --out " + out.string(), dir_);
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const json log = json::parse(readText(out / "log.json"));
  const json summary = json::parse(readText(out / "summary.json"));
  const int keyframes = log["keyframes"].get<int>();
  EXPECT_GT(keyframes, 10) << "nearly every frame is a keyframe with CNN-SVO's parameters";
  EXPECT_EQ(log["depth"]["keyframes_seeded"].get<int>(), keyframes);
  EXPECT_EQ(countLines(readText(out / "keyframes_tum.txt")), keyframes);
  EXPECT_EQ(countLines(readText(out / "keyframes_kitti.txt")), keyframes);
  EXPECT_EQ(summary["pairs"].get<int>(), keyframes);
  const std::string first_keyframe = readText(out / "keyframes_tum.txt").substr(0, 2);
  EXPECT_EQ(first_keyframe, readText(out / "frames_tum.txt").substr(0, 2)) << "frame 0 starts both";
}

TEST_F(Apps, MainProgramLogsHowTrackingRecoveredAfterBlankFrames) {
  // A drive that goes blank for frames 20-24: the losses and the recovery after them are in
  // log.json, the recovery with the path it took.
  const fs::path seq = synthDrive("--frames 36 --faults blank:20-24");
  ASSERT_FALSE(HasFailure());
  const auto r = runCommand((kBin / "cnnsvo").string() + " " + seq.string() + " --sync --out " + (dir_ / "out").string(), dir_);
  ASSERT_EQ(r.exit_code, 0) << r.err;
  std::ifstream log_in(dir_ / "out" / "log.json");
  const json log = json::parse(log_in);
  ASSERT_FALSE(log["tracking_losses"].empty());
  EXPECT_EQ(log["tracking_losses"][0]["frame"].get<int>(), 20);
  ASSERT_FALSE(log["tracking_recoveries"].empty()) << r.out;
  const json& first = log["tracking_recoveries"][0];
  EXPECT_GT(first["frame"].get<int>(), 24);
  EXPECT_LE(first["frame"].get<int>(), 30);
  EXPECT_TRUE(first["by"] == "closest keyframe" || first["by"] == "depth prior") << first;
  EXPECT_NE(r.out.find("tracking recovered"), std::string::npos) << r.out;
  // The top view marks the lost frames with red crosses (more red than the legend's swatch).
  EXPECT_GT(redPixels(dir_ / "out" / "trajectory.png"), 200);
}

TEST_F(Apps, MainProgramRunsTheVulkanNetwork) {
  // The network on lavapipe at a small input (128x64) with random weights: the depth is
  // meaningless, so tracking may be lost; what is checked is that the Vulkan backend runs
  // inside the system, is timed and is named.
  const std::string cmd = (kBin / "cnnsvo").string() + " --cache-dir " + (dir_ / "cache").string() +
                          " --builtin-frames 6 --depth vulkan --random-weights 3 --net-size 128x64 "
                          "--sync --out " + (dir_ / "out").string();
  const auto r = runCommand(cmd, dir_);
  ASSERT_EQ(r.exit_code, 0) << r.err;
  EXPECT_NE(r.out.find("monodepth ResNet50 on Vulkan"), std::string::npos) << r.out;
  std::ifstream log_in(dir_ / "out" / "log.json");
  const json log = json::parse(log_in);
  EXPECT_EQ(log["depth_prior"], "vulkan");
  EXPECT_GE(log["timings_ms"]["depth_prior_calls"].get<int>(), 1);
  EXPECT_GT(log["timings_ms"]["depth_prior_per_keyframe_median"].get<double>(), 0.0);
  EXPECT_EQ(log["frames"].get<int>(), 6);
  // Threaded, the network on lavapipe (hundreds of ms per keyframe) is slower than the camera's
  // 100 ms per frame: keyframes arriving meanwhile take the SVO prior, and the run says why
  // (the network's time against the camera's), not that the frames should be paced. Where the
  // random depth loses tracking, each recovery from the depth prior runs the network on the
  // tracker's thread and the tracker keeps the network's pace (weights 3: 12-14 of 20 frames
  // lost, 224 ms per frame); weights 7 keep tracking, so the tracker outruns the network.
  const auto threaded = runCommand((kBin / "cnnsvo").string() + " --cache-dir " + (dir_ / "cache").string() +
                                       " --builtin-frames 20 --depth vulkan --random-weights 7 --net-size 128x64 "
                                       "--out " + (dir_ / "threaded").string(),
                                   dir_);
  ASSERT_EQ(threaded.exit_code, 0) << threaded.err;
  std::ifstream threaded_log_in(dir_ / "threaded" / "log.json");
  const json threaded_log = json::parse(threaded_log_in);
  ASSERT_LT(threaded_log["timings_ms"]["tracking_per_frame_median"].get<double>(),
            threaded_log["timings_ms"]["depth_prior_per_keyframe_median"].get<double>())
      << "the tracker kept the network's pace (lost, recovering from the depth prior): " << threaded.out;
  ASSERT_GE(threaded_log["depth"]["requests_skipped"].get<int>(), 1) << threaded.out;
  EXPECT_NE(threaded.out.find("the depth prior takes "), std::string::npos) << threaded.out;
  EXPECT_NE(threaded.out.find(" ms per keyframe, the camera 100 ms per frame"), std::string::npos) << threaded.out;
  EXPECT_EQ(threaded.out.find("--playback-rate 1 paces"), std::string::npos) << threaded.out;
  // Network options are checked before anything runs.
  const auto no_weights = runCommand((kBin / "cnnsvo").string() + " --cache-dir " +
                                         (dir_ / "cache").string() + " --builtin-frames 6 --depth cpu",
                                     dir_);
  EXPECT_EQ(no_weights.exit_code, 2);
  EXPECT_NE(no_weights.err.find("--random-weights"), std::string::npos) << no_weights.err;
  const auto bad_size = runCommand((kBin / "cnnsvo").string() + " --cache-dir " + (dir_ / "cache").string() +
                                       " --builtin-frames 6 --depth cpu --random-weights 1 --net-size 100x64",
                                   dir_);
  EXPECT_EQ(bad_size.exit_code, 2);
  EXPECT_NE(bad_size.err.find("--net-size"), std::string::npos) << bad_size.err;
}

TEST_F(Apps, TrackingBenchmarkOfADriveWithNothingTrackedHasNoErrorFigures) {
  // Every frame blank: no frame is tracked, so there is no median error and no ATE; they were
  // printed as 0.0 mm and scale 1.0, a perfect run.
  const auto r = runCommand((kBin / "cnnsvo-bench-tracking").string() + " --frames 10 --size 768x256 --faults blank:0-9 --json",
                            dir_);
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const json j = json::parse(r.out);
  EXPECT_EQ(j.at("failures").get<int>(), 10);
  EXPECT_EQ(j.at("tracked_frames").get<int>(), 0);
  for (const char* key : {"median_translation_error_m", "max_translation_error_m", "ate_sim3_m", "sim3_scale"})
    EXPECT_TRUE(j.at(key).is_null()) << key << ": " << j.at(key);
  EXPECT_NE(r.err.find("ATE (Sim3, tracked frames): none (fewer than 3 tracked frames)"), std::string::npos) << r.err;
}

TEST_F(Apps, TrackingBenchmarkJsonHasTheMedianThe95thPercentileAndTheBreakdown) {
  const auto r = runCommand((kBin / "cnnsvo-bench-tracking").string() +
                                " --frames 12 --size 768x256 --speed 2 --runs 2 --json",
                            dir_);
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const json j = json::parse(r.out);  // stdout is exactly one JSON object
  const double median = j.at("median_ms").get<double>(), p95 = j.at("p95_ms").get<double>();
  EXPECT_GT(median, 0.0);
  EXPECT_GE(p95, median);
  double parts = 0;
  for (const char* c : {"pyramid", "sparse_alignment", "reprojection", "optimization", "keyframe", "other"}) {
    SCOPED_TRACE(c);
    const double m = j.at("breakdown").at(c).at("median_ms").get<double>();
    EXPECT_GE(m, 0.0);
    EXPECT_GE(j.at("breakdown").at(c).at("p95_ms").get<double>(), m);
    parts += m;
  }
  EXPECT_GT(j.at("breakdown").at("pyramid").at("median_ms").get<double>(), 0.0);
  // Per frame the components add up to the frame's time ("other" is the remainder).
  for (const auto& f : j.at("per_frame")) {
    const double sum = f.at("pyramid_ms").get<double>() + f.at("sparse_alignment_ms").get<double>() +
                       f.at("reprojection_ms").get<double>() + f.at("optimization_ms").get<double>() +
                       f.at("keyframe_ms").get<double>();
    EXPECT_LE(sum, f.at("ms").get<double>() + 1e-6);
  }
  EXPECT_GT(parts, 0.0);
  EXPECT_NE(r.err.find("p95 ms"), std::string::npos) << "the table goes to stderr";
}

// cnnsvo-convergence's JSON as the issue names it, consistent with itself, and its PNG.
// `updates`: the most updates a seed can take (re-fed keyframes + following frames).
void expectConvergenceJson(const json& j, int updates) {
  for (const char* prior : {"cnn", "svo", "svo_own_test"}) {
    SCOPED_TRACE(prior);
    if (std::string(prior) == "svo_own_test" && j.at(prior).is_null()) continue;
    const json& p = std::string(prior) == "svo_own_test" ? j.at(prior).at("result") : j.at(prior);
    const int seeds = p.at("seeds").get<int>(), converged = p.at("converged").get<int>();
    EXPECT_GT(seeds, 0);
    EXPECT_LE(converged, seeds);
    int sum = 0;
    for (const auto& n : p.at("updates_histogram")) sum += n.get<int>();
    EXPECT_EQ(sum, converged);
    EXPECT_EQ(p.at("updates_histogram").size(), size_t(updates));
    // A statistic of no seeds is null, not 0 (an empty bin once read as a perfect one).
    for (const char* key : {"wrong_fraction", "accurate_fraction", "median_updates", "median_converged_error"})
      EXPECT_EQ(p.at(key).is_null(), converged == 0) << key;
    if (converged > 0) {
      const double wrong = p.at("wrong_fraction").get<double>();
      EXPECT_GE(wrong, 0.0);
      EXPECT_LE(wrong, 1.0);
      const double accurate = p.at("accurate_fraction").get<double>();
      EXPECT_GE(accurate, 0.0);
      EXPECT_LE(accurate + wrong, 1.0 + 1e-12) << "within 2 % and over 5 % are disjoint";
      EXPECT_GE(p.at("median_updates").get<double>(), 1.0);
    }
    ASSERT_EQ(p.at("error_curve").size(), size_t(updates + 1));
    ASSERT_EQ(p.at("sigma_curve").size(), size_t(updates + 1));
    EXPECT_EQ(p.at("curve").at(0).at("seeds").get<int>(), seeds);
    for (const auto& c : p.at("curve"))
      EXPECT_EQ(c.at("mean_abs_error").is_null(), c.at("seeds").get<int>() == 0) << c;
    // The converged seeds by true depth: five bins, 0-10-20-30-50 m and beyond (null), that
    // partition them.
    const json& bins = p.at("by_depth");
    ASSERT_EQ(bins.size(), 5u);
    int in_bins = 0;
    for (const auto& b : bins) {
      in_bins += b.at("converged").get<int>();
      for (const char* key : {"wrong_fraction", "median_error", "median_sigma"})
        EXPECT_EQ(b.at(key).is_null(), b.at("converged").get<int>() == 0) << key << " of " << b;
    }
    EXPECT_EQ(in_bins, converged);
    EXPECT_EQ(bins.at(0).at("min_m").get<double>(), 0.0);
    EXPECT_EQ(bins.at(1).at("min_m").get<double>(), bins.at(0).at("max_m").get<double>());
    EXPECT_TRUE(bins.at(4).at("max_m").is_null());
  }
  // The CNN prior starts at 1/6 relative deviation (sigma = 1/(6 d) on mu = 1/d).
  EXPECT_NEAR(j.at("cnn").at("sigma_curve").at(0).get<double>(), 1.0 / 6.0, 1e-9);
}

// The share of a prior's converged seeds that converged within `updates` updates.
double convergedWithin(const json& prior, int updates) {
  int within = 0;
  const json& histogram = prior.at("updates_histogram");
  for (int k = 0; k < updates && k < int(histogram.size()); ++k) within += histogram.at(size_t(k)).get<int>();
  return double(within) / prior.at("converged").get<double>();
}

TEST_F(Apps, UnderTheCnnSeedsRelativeTestTheDefaultDriveMeetsIssue6sConvergenceAcceptance) {
  // Issue 6: on the synthetic drive the CNN prior converges in <= 3 updates median, the SVO
  // prior clearly later, and >= 95 % of the converged CNN seeds lie within 2 % of the truth.
  // With the CNN seeds held to sigma < mu / 25 (seed_convergence_relative: cnn) and both priors
  // to that test (measured on scenes 1-6: CNN median 2-3, 95.3-98.7 % within 2 %; SVO median
  // 4-5, and no SVO seed converged in fewer than 4 updates, where 51-78 % of the CNN seeds had).
  // Not the default: the tracker then has 28 % fewer matches (docs/BENCHMARKS.md).
  const fs::path config = write("relative.yaml", "seed_convergence_relative: cnn\n");
  const auto r = runCommand((kBin / "cnnsvo-convergence").string() + " --config " + config.string() + " --json", dir_);
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const json j = json::parse(r.out);
  EXPECT_EQ(j.at("convergence_test"), (json{{"relative", true}, {"threshold", 25.0}}));
  expectConvergenceJson(j, 5);  // the SVO prior's own-test result too
  const json& cnn = j.at("cnn");
  const json& svo = j.at("svo");
  const int cnn_median = int(cnn.at("median_updates").get<double>());
  std::cout << "CNN prior: " << cnn.at("converged") << " converged, median " << cnn_median << " updates, "
            << 100 * cnn.at("accurate_fraction").get<double>() << " % within 2 %, "
            << 100 * convergedWithin(cnn, cnn_median) << " % by its median; SVO prior: median "
            << svo.at("median_updates") << " updates, " << 100 * convergedWithin(svo, cnn_median) << " % by then\n";
  ASSERT_GT(cnn.at("converged").get<int>(), 100);
  EXPECT_LE(cnn_median, 3);
  EXPECT_GE(cnn.at("accurate_fraction").get<double>(), 0.95);
  // Clearly more: a later median, and by the CNN prior's median (which half its seeds reach) a
  // tenth of the SVO prior's at most.
  EXPECT_GT(svo.at("median_updates").get<double>(), cnn_median);
  EXPECT_LE(convergedWithin(svo, cnn_median), 0.1);
  // The mapper's own test for SVO-prior seeds, z_range / 50, reported beside: there they pass
  // sooner (measured: median 3, 93.2 % within 2 %).
  const json& own = j.at("svo_own_test");
  EXPECT_EQ(own.at("relative"), false);
  EXPECT_EQ(own.at("threshold").get<double>(), 50.0);
  EXPECT_EQ(own.at("result").at("seeds"), svo.at("seeds")) << "the same seeds";
  EXPECT_GT(own.at("result").at("converged").get<int>(), svo.at("converged").get<int>());
  EXPECT_NE(r.err.find("svo (own)"), std::string::npos) << r.err;
}

TEST_F(Apps, WithAnExactDepthPriorTheIssuesOwnTestMeetsIssue6sConvergenceAcceptance) {
  // CNN-SVO's test for every seed (sigma < z_range / 50, the default) with a depth prior that
  // has no error of its own: far seeds pass it at their first match, so the >= 95 % within 2 %
  // then says that the filter keeps a right prior right (wrong matches pull seeds away), not how
  // much of a network's error it removes (measured: CNN 316 converged, median 1, 96.2 % within
  // 2 %, 2.5 % wrong; SVO median 3; 95.9-99.3 % over scenes 1-6 earlier; with the simulated network
  // 37.0 %, docs/BENCHMARKS.md).
  const auto r = runCommand((kBin / "cnnsvo-convergence").string() +
                                " --network-scale 1 --network-smooth 0 --network-noise 0 --json",
                            dir_);
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const json j = json::parse(r.out);
  EXPECT_EQ(j.at("convergence_test"), (json{{"relative", false}, {"threshold", 50.0}}));
  EXPECT_TRUE(j.at("svo_own_test").is_null()) << "one test for both priors";
  const json& cnn = j.at("cnn");
  const json& svo = j.at("svo");
  std::cout << "CNN prior: " << cnn.at("converged") << " converged, median " << cnn.at("median_updates")
            << " updates, " << 100 * cnn.at("accurate_fraction").get<double>() << " % within 2 %, "
            << 100 * cnn.at("wrong_fraction").get<double>() << " % wrong; SVO prior: median "
            << svo.at("median_updates") << " updates\n";
  ASSERT_GT(cnn.at("converged").get<int>(), 200);
  EXPECT_LE(cnn.at("median_updates").get<double>(), 3.0);
  EXPECT_GE(svo.at("median_updates").get<double>(), cnn.at("median_updates").get<double>() + 2);
  EXPECT_GE(cnn.at("accurate_fraction").get<double>(), 0.95);
  EXPECT_LE(cnn.at("wrong_fraction").get<double>(), 0.05);
}

TEST_F(Apps, ConvergenceExperimentOnARenderedDriveAndOnADatasetFolder) {
  const fs::path png = dir_ / "convergence.png";
  const auto r = runCommand((kBin / "cnnsvo-convergence").string() +
                                " --frames 14 --size 480x144 --every 6 --updates 4 --json --plot " + png.string(),
                            dir_);
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const json j = json::parse(r.out);  // stdout is exactly one JSON object
  EXPECT_EQ(j.at("reference_keyframes").get<int>(), 2);  // frames 0 and 6 (12 + 4 > 13)
  EXPECT_EQ(j.at("convergence_test"), (json{{"relative", false}, {"threshold", 50.0}}));
  EXPECT_TRUE(j.at("svo_own_test").is_null());
  expectConvergenceJson(j, 4);
  EXPECT_NE(r.err.find("median upd"), std::string::npos) << "the table goes to stderr";
  const cv::Mat plot = cv::imread(png.string());
  ASSERT_FALSE(plot.empty());
  EXPECT_GT(plot.cols, 800);

  // The mapper's re-fed keyframes: references from frame 3 on (3 and 9), each fed frames 0-2 /
  // 6-8 before its following frames.
  const auto refed = runCommand((kBin / "cnnsvo-convergence").string() +
                                    " --frames 14 --size 480x144 --every 6 --updates 4 --refeed 3 --json",
                                dir_);
  ASSERT_EQ(refed.exit_code, 0) << refed.err;
  const json rj = json::parse(refed.out);
  EXPECT_EQ(rj.at("reference_keyframes").get<int>(), 2);
  EXPECT_EQ(rj.at("refeed_keyframes").get<int>(), 3);
  EXPECT_EQ(j.at("refeed_keyframes").get<int>(), 0) << "the paper's protocol by default";
  expectConvergenceJson(rj, 3 + 4);  // a seed measures the 3 re-fed keyframes and 4 frames

  // A simulated network without its errors: the CNN prior starts at the truth but for the
  // blur across depth edges and the 80 m clamp (default network: 9 % mean error).
  const auto exact = runCommand((kBin / "cnnsvo-convergence").string() +
                                    " --frames 14 --size 480x144 --every 6 --updates 4 --json"
                                    " --network-scale 1 --network-smooth 0 --network-noise 0",
                                dir_);
  ASSERT_EQ(exact.exit_code, 0) << exact.err;
  const json ej = json::parse(exact.out);
  EXPECT_EQ(ej.at("simulated_network").at("scale").get<double>(), 1.0);
  EXPECT_EQ(j.at("simulated_network").at("scale").get<double>(), 1.08);
  const double exact_error = ej.at("cnn").at("error_curve").at(0).get<double>();
  const double default_error = j.at("cnn").at("error_curve").at(0).get<double>();
  std::cout << "CNN prior's mean error: default network " << 100 * default_error << " %, exact "
            << 100 * exact_error << " %\n";
  EXPECT_LT(exact_error, 0.01);
  EXPECT_GT(default_error, 0.05);

  // A drive written by cnnsvo-synth: poses and depth_gt/ from the folder.
  const fs::path seq = synthDrive("--frames 8 --size 480x144");
  ASSERT_FALSE(HasFailure());
  const auto d = runCommand((kBin / "cnnsvo-convergence").string() + " " + seq.string() +
                                " --every 4 --updates 3 --params svo --json",
                            dir_);
  ASSERT_EQ(d.exit_code, 0) << d.err;
  const json dj = json::parse(d.out);
  EXPECT_EQ(dj.at("reference_keyframes").get<int>(), 2);  // frames 0 and 4
  EXPECT_EQ(dj.at("convergence_test"), (json{{"relative", false}, {"threshold", 200.0}})) << "SVO's test for all";
  EXPECT_TRUE(dj.at("svo_own_test").is_null());
  EXPECT_EQ(dj.at("skipped_references").get<int>(), 0);
  expectConvergenceJson(dj, 3);
  // --frames on a dataset takes its first frames: 7 leave room for the updates of frame 0 only.
  const auto first = runCommand((kBin / "cnnsvo-convergence").string() + " " + seq.string() +
                                    " --every 4 --updates 3 --frames 7 --json",
                                dir_);
  ASSERT_EQ(first.exit_code, 0) << first.err;
  EXPECT_EQ(json::parse(first.out).at("reference_keyframes").get<int>(), 1);
  // A blank reference frame seeds nothing: it is left out and counted, not an error.
  const fs::path blank = dir_ / "blank";
  const auto made = runCommand((kBin / "cnnsvo-synth").string() + " --frames 8 --size 480x144 --faults blank:4-4 --out " +
                                   blank.string(), dir_);
  ASSERT_EQ(made.exit_code, 0) << made.err;
  const auto b = runCommand((kBin / "cnnsvo-convergence").string() + " " + blank.string() +
                                " --every 4 --updates 3 --json",
                            dir_);
  ASSERT_EQ(b.exit_code, 0) << b.err;
  const json bj = json::parse(b.out);
  EXPECT_EQ(bj.at("reference_keyframes").get<int>(), 1);
  EXPECT_EQ(bj.at("skipped_references").get<int>(), 1);
  EXPECT_NE(b.err.find("1 left out: no corner with ground-truth depth"), std::string::npos) << b.err;

  // Without ground-truth depth the experiment cannot judge seeds: a one-line error naming it.
  fs::remove_all(seq / "depth_gt");
  const auto no_gt = runCommand((kBin / "cnnsvo-convergence").string() + " " + seq.string(), dir_);
  EXPECT_NE(no_gt.exit_code, 0);
  EXPECT_NE(no_gt.err.find("depth_gt"), std::string::npos) << no_gt.err;
  EXPECT_EQ(countLines(no_gt.err), 1) << no_gt.err;
  const auto missing = runCommand((kBin / "cnnsvo-convergence").string() + " " + (dir_ / "missing").string(), dir_);
  EXPECT_NE(missing.exit_code, 0);
  EXPECT_NE(missing.err.find("missing"), std::string::npos) << missing.err;
  for (const std::string& args : {std::string("--updates 0"), std::string("--every 0"), std::string("--refeed -1"),
                                  std::string("--network-scale 0"), std::string("--network-noise -0.1"),
                                  std::string("--network-noise 1e9"), std::string("--network-smooth 2.5"),
                                  std::string("--network-scale 1e3"), "--plot " + (dir_ / "no-such-folder" / "x.png").string()}) {
    const auto bad = runCommand((kBin / "cnnsvo-convergence").string() + " --frames 4 " + args, dir_);
    EXPECT_NE(bad.exit_code, 0) << args;
    EXPECT_NE(bad.err.find(args.substr(0, args.find(' '))), std::string::npos) << bad.err;
    EXPECT_EQ(countLines(bad.err), 1) << bad.err;
  }
}

TEST_F(Apps, TrackingBenchmarkRunsOnADatasetFolderAsOnTheSameDriveInMemory) {
  // The same drive twice: written by cnnsvo-synth and read back as DATASET, and rendered in
  // memory. Tracking on both gives the same figures up to the files' rounding of the poses.
  // (At 640x192 the first frame has too few corners and nothing was tracked: the figures agreed
  // as nulls, once as zeros.)
  // 1232 px wide: a multiple of 16, which the KITTI reader does not crop, so both see one image.
  const fs::path seq = synthDrive("--frames 10 --size 1232x376");
  ASSERT_FALSE(HasFailure());
  const auto from_folder = runCommand((kBin / "cnnsvo-bench-tracking").string() + " " + seq.string() + " --json", dir_);
  ASSERT_EQ(from_folder.exit_code, 0) << from_folder.err;
  const auto in_memory = runCommand((kBin / "cnnsvo-bench-tracking").string() + " --frames 10 --size 1232x376 --json", dir_);
  ASSERT_EQ(in_memory.exit_code, 0) << in_memory.err;
  const json a = json::parse(from_folder.out), b = json::parse(in_memory.out);
  EXPECT_NE(a.at("source").get<std::string>().find("drive"), std::string::npos);
  EXPECT_EQ(a.at("size"), "1232x376");
  EXPECT_EQ(b.at("size"), "1232x376");
  ASSERT_GE(a.at("tracked_frames").get<int>(), 8);
  ASSERT_GE(b.at("tracked_frames").get<int>(), 8);
  EXPECT_EQ(a.at("per_frame").size(), 10u);
  EXPECT_EQ(a.at("keyframes"), b.at("keyframes"));
  EXPECT_EQ(a.at("failures"), b.at("failures"));
  EXPECT_NEAR(a.at("path_length_m").get<double>(), b.at("path_length_m").get<double>(), 1e-6);
  EXPECT_NEAR(a.at("median_translation_error_m").get<double>(), b.at("median_translation_error_m").get<double>(),
              0.005);

  fs::remove_all(seq / "depth_gt");
  const auto no_gt = runCommand((kBin / "cnnsvo-bench-tracking").string() + " " + seq.string(), dir_);
  EXPECT_NE(no_gt.exit_code, 0);
  EXPECT_NE(no_gt.err.find("depth_gt"), std::string::npos) << no_gt.err;
}

TEST_F(Apps, MainProgramPacesTheFramesByTheirTimestamps) {
  // --playback-rate 1 feeds the frames as the camera delivered them (10 Hz): 12 frames take at
  // least 1.1 s, and the threaded run's depth worker (a few ms per small map) skips none; at
  // 4 x they take at least a quarter of that. A negative rate is refused.
  const fs::path seq = synthDrive("--frames 12 --size 768x256");
  ASSERT_FALSE(HasFailure());
  for (const double rate : {1.0, 4.0}) {
    const auto start = std::chrono::steady_clock::now();
    const auto r = runCommand((kBin / "cnnsvo").string() + " " + seq.string() + " --playback-rate " +
                                  std::to_string(rate) + " --out " + (dir_ / "out").string(), dir_);
    const double wall_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
    ASSERT_EQ(r.exit_code, 0) << r.err;
    EXPECT_GE(wall_s, 1.1 / rate) << "rate " << rate;
    std::ifstream log_in(dir_ / "out" / "log.json");
    const json log = json::parse(log_in);
    EXPECT_EQ(log["playback_rate"].get<double>(), rate);
    if (rate == 1.0) {
      EXPECT_EQ(log["depth"]["requests_skipped"].get<int>(), 0);
    }
  }
  const auto bad = runCommand((kBin / "cnnsvo").string() + " " + seq.string() + " --playback-rate -1", dir_);
  EXPECT_NE(bad.exit_code, 0);
  EXPECT_NE(bad.err.find("--playback-rate"), std::string::npos) << bad.err;
}

TEST_F(Apps, MainProgramLogsProgressAsWholeLinesWhenStderrIsNotATerminal) {
  // stderr is a file here (as in CI or a script's log): a line at each tenth of the frames, no
  // carriage-return redraws that the file would keep as one line.
  const fs::path seq = synthDrive("--frames 20 --size 768x256");
  ASSERT_FALSE(HasFailure());
  const auto r = runCommand((kBin / "cnnsvo").string() + " " + seq.string() + " --sync --out " +
                                (dir_ / "out").string(), dir_);
  ASSERT_EQ(r.exit_code, 0) << r.err;
  EXPECT_EQ(r.err.find('\r'), std::string::npos) << r.err;
  for (int tenth = 1; tenth <= 10; ++tenth)
    EXPECT_NE(r.err.find("cnnsvo: " + std::to_string(2 * tenth) + "/20 (" + std::to_string(10 * tenth) + " %)"),
              std::string::npos) << r.err;
}

TEST_F(Apps, MainProgramInterruptedWritesTheFramesDoneAndExitsWith130) {
  // Ctrl-C once a tenth of a paced 60-frame drive (6 s at 10 Hz) is done: the run stops after
  // the frame in hand, the outputs hold the frames done, the logs say why, the status is
  // 128 + SIGINT.
  const fs::path seq = synthDrive("--frames 60 --size 768x256");
  ASSERT_FALSE(HasFailure());
  const fs::path out = dir_ / "out";
  const auto r = interruptOnceStderrShows(
      (kBin / "cnnsvo").string() + " " + seq.string() + " --playback-rate 1 --out " + out.string(), "(10 %)");
  EXPECT_EQ(r.exit_code, 130) << r.err;
  EXPECT_NE(r.err.find("interrupted by SIGINT; the outputs hold its first "), std::string::npos) << r.err;
  const int frames = countLines(readText(out / "frames_kitti.txt"));
  EXPECT_GE(frames, 6);
  EXPECT_LT(frames, 60);
  std::ifstream log_in(out / "log.json");
  const json log = json::parse(log_in);
  EXPECT_EQ(log["frames"].get<int>(), frames);
  EXPECT_EQ(log["frames_in_dataset"].get<int>(), 60);
  EXPECT_EQ(log["stopped_early"], "interrupted by SIGINT");
  std::ifstream summary_in(out / "summary.json");
  EXPECT_EQ(json::parse(summary_in)["stopped_early"], "interrupted by SIGINT");
  EXPECT_TRUE(fs::exists(out / "trajectory.png"));
  // A run to the end says it was not stopped.
  const auto whole = runCommand((kBin / "cnnsvo").string() + " " + seq.string() + " --sync --out " + out.string(), dir_);
  ASSERT_EQ(whole.exit_code, 0) << whole.err;
  std::ifstream whole_log(out / "log.json");
  EXPECT_TRUE(json::parse(whole_log)["stopped_early"].is_null());
}

TEST_F(Apps, MainProgramInterruptedAfterItsLastFrameSaysSoAndExitsWith130) {
  // Ctrl-C once every frame is fed, while the depth worker still runs the CPU network on the
  // last keyframes (seconds each): it was heard by no one, and the run exited 0. Now the run,
  // whole, says the signal came after its last frame and exits 130.
  const fs::path out = dir_ / "out";
  const auto r = interruptOnceStderrShows((kBin / "cnnsvo").string() + " --builtin-frames 12 --cache-dir " +
                                              (dir_ / "cache").string() +
                                              " --depth cpu --random-weights 1 --net-size 256x128 --out " +
                                              out.string(),
                                          "cnnsvo: 12/12 (100 %)");
  EXPECT_EQ(r.exit_code, 130) << r.err;
  EXPECT_EQ(countLines(readText(out / "frames_kitti.txt")), 12) << r.err;
  EXPECT_NE(r.err.find("cnnsvo: SIGINT after the last frame; the outputs are complete"), std::string::npos) << r.err;
  std::ifstream log_in(out / "log.json");
  EXPECT_TRUE(json::parse(log_in)["stopped_early"].is_null()) << "every frame was tracked";
}

TEST(InterruptRequest, ASignalRepeatedWithinASecondIsTheSameRequestALaterOneQuits) {
  // GNU timeout sends SIGTERM to the program and then to its process group: a repeat in quick
  // succession must not take the default action, which quits before the outputs are written.
  // A second signal a second or more later (a user's second Ctrl-C) still quits at once.
  GTEST_FLAG_SET(death_test_style, "threadsafe");
  EXPECT_EXIT(
      {
        const cnnsvo::apps::InterruptRequest interrupt;
        std::raise(SIGTERM);
        std::raise(SIGTERM);
        if (!interrupt.requested() || interrupt.signalName() != "SIGTERM" || interrupt.exitStatus() != 143) std::_Exit(1);
        std::this_thread::sleep_for(std::chrono::milliseconds(1100));
        std::raise(SIGINT);
        std::_Exit(2);  // not reached: the late signal takes the default action
      },
      ::testing::KilledBySignal(SIGINT), "");
  {
    const cnnsvo::apps::InterruptRequest interrupt;
    std::raise(SIGINT);
    std::raise(SIGINT);
    EXPECT_TRUE(interrupt.requested());
    EXPECT_EQ(interrupt.exitStatus(), 130);
  }
}

TEST_F(Apps, MainProgramPacedAcrossALongGapStopsAtOnceWhenInterrupted) {
  // The recording pauses for 11 days after its 10th frame: a paced run says it waits for the
  // 11th, and Ctrl-C during that wait stops it at once with the 10 frames done (it slept through
  // the signal until the frame's time; interruptOnceStderrShows kills a run that does not stop).
  const fs::path seq = synthDrive("--frames 20 --size 768x256");
  ASSERT_FALSE(HasFailure());
  std::string times;
  for (int i = 0; i < 20; ++i) times += std::to_string(0.1 * i + (i >= 10 ? 1e6 : 0.0)) + "\n";
  write(seq.filename().string() + "/times.txt", times);
  const fs::path out = dir_ / "out";
  const auto r = interruptOnceStderrShows((kBin / "cnnsvo").string() + " " + seq.string() +
                                              " --playback-rate 1 --out " + out.string(),
                                          "(Ctrl-C stops the run)");
  EXPECT_EQ(r.exit_code, 130) << r.err;
  EXPECT_EQ(countLines(readText(out / "frames_kitti.txt")), 10) << r.err;
  EXPECT_NE(r.err.find("cnnsvo: warning: frame 10's timestamp is 1e+06 s after frame 9's: waiting "),
            std::string::npos) << r.err;
  EXPECT_NE(r.err.find(" s at --playback-rate 1 (Ctrl-C stops the run)"), std::string::npos) << r.err;
  // Rates too slow to mean anything (and whose waits would overflow) are refused.
  const auto crawl = runCommand((kBin / "cnnsvo").string() + " " + seq.string() + " --playback-rate 1e-300", dir_);
  EXPECT_EQ(crawl.exit_code, 2) << crawl.err;
  EXPECT_NE(crawl.err.find("--playback-rate"), std::string::npos) << crawl.err;
  EXPECT_NE(crawl.err.find("at least 0.001"), std::string::npos) << crawl.err;
}

TEST_F(Apps, MainProgramAFrameThatBreaksMidRunKeepsTheFramesBeforeIt) {
  // The 31st image is truncated: the run stops there with a one-line error naming the file,
  // exit status 2, and the outputs of the 30 frames before it written into OUT/partial/.
  const fs::path seq = synthDrive("--frames 40 --size 768x256");
  ASSERT_FALSE(HasFailure());
  const fs::path png = seq / "image_0" / "000030.png";
  fs::resize_file(png, fs::file_size(png) / 2);
  const fs::path out = dir_ / "out";
  const auto r = runCommand((kBin / "cnnsvo").string() + " " + seq.string() + " --sync --out " + out.string(), dir_);
  EXPECT_EQ(r.exit_code, 2) << r.err;
  const std::string last_line = r.err.substr(r.err.rfind("cnnsvo: error: "));
  EXPECT_EQ(countLines(last_line), 1) << r.err;
  EXPECT_NE(last_line.find(png.string()), std::string::npos) << r.err;
  EXPECT_NE(last_line.find("first 30 of 40 frames are in " + (out / "partial").string()), std::string::npos) << r.err;
  EXPECT_EQ(countLines(readText(out / "partial" / "frames_kitti.txt")), 30);
  std::ifstream log_in(out / "partial" / "log.json");
  const json log = json::parse(log_in);
  EXPECT_NE(log["stopped_early"].get<std::string>().find("000030.png"), std::string::npos);
  // A file where OUT/partial would go is refused before the run: found after it, the run's
  // outputs and the reason it stopped were both lost.
  const fs::path other = dir_ / "other";
  fs::create_directories(other);
  std::ofstream(other / "partial") << "not a folder\n";
  const auto refused = runCommand((kBin / "cnnsvo").string() + " " + seq.string() + " --sync --out " + other.string(), dir_);
  EXPECT_EQ(refused.exit_code, 2) << refused.err;
  EXPECT_NE(refused.err.find("cnnsvo: error: " + (other / "partial").string() + ": folder: expected a folder"),
            std::string::npos)
      << refused.err;
  EXPECT_EQ(refused.err.find("cnnsvo ["), std::string::npos) << "no frame was run: " << refused.err;
  EXPECT_FALSE(fs::exists(other / "log.json"));
}

TEST_F(Apps, MainProgramWritesItsOutputsAsASet) {
  // A run with ground truth writes errors.png; a later run without it into the same folder
  // takes it away with the rest of the earlier set. A run that cannot write one file (a folder
  // in map.ply's place) fails with exit status 2 and leaves the earlier run's files as they
  // were, with none of its temporary ones.
  const fs::path seq = synthDrive("--frames 12");
  ASSERT_FALSE(HasFailure());
  const fs::path out = dir_ / "out";
  const std::string run = (kBin / "cnnsvo").string() + " " + seq.string() + " --sync --out " + out.string();
  ASSERT_EQ(runCommand(run, dir_).exit_code, 0);
  EXPECT_TRUE(fs::exists(out / "errors.png"));
  fs::rename(seq / "poses.txt", dir_ / "poses.txt");
  const auto without_gt = runCommand(run, dir_);
  ASSERT_EQ(without_gt.exit_code, 0) << without_gt.err;
  EXPECT_FALSE(fs::exists(out / "errors.png")) << "an earlier run's plot beside this run's outputs";
  EXPECT_TRUE(json::parse(readText(out / "summary.json"))["keyframe_ate_rmse"].is_null());
  EXPECT_EQ(json::parse(readText(out / "summary.json"))["evaluation_skipped"],
            "no ground truth (the dataset has none; --ground-truth names a file)");
  const std::string log_before = readText(out / "log.json"), summary_before = readText(out / "summary.json");
  fs::rename(dir_ / "poses.txt", seq / "poses.txt");  // this run would evaluate and plot again
  fs::remove(out / "map.ply");
  fs::create_directory(out / "map.ply");
  const auto blocked = runCommand(run, dir_);
  EXPECT_EQ(blocked.exit_code, 2) << blocked.err;
  const size_t error_at = blocked.err.rfind("cnnsvo: error: ");
  ASSERT_NE(error_at, std::string::npos) << blocked.err;
  const std::string error_line = blocked.err.substr(error_at);
  EXPECT_NE(error_line.find("map.ply"), std::string::npos) << error_line;
  EXPECT_EQ(countLines(error_line), 1) << error_line;
  EXPECT_EQ(readText(out / "log.json"), log_before);
  EXPECT_EQ(readText(out / "summary.json"), summary_before);
  EXPECT_FALSE(fs::exists(out / "errors.png"));
  for (const auto& entry : fs::directory_iterator(out))
    EXPECT_EQ(entry.path().filename().string().rfind(".incoming-", 0), std::string::npos) << entry.path();
  // A write that fails names the output, not the temporary file it was writing (here one that
  // cannot be created: a folder holding a file is in its place).
  fs::remove(out / "map.ply");
  fs::create_directories(out / ".incoming-log.json" / "in_the_way");
  const auto unwritable = runCommand(run, dir_);
  EXPECT_EQ(unwritable.exit_code, 2) << unwritable.err;
  const std::string log_error = unwritable.err.substr(std::min(unwritable.err.rfind("cnnsvo: error: "), unwritable.err.size()));
  EXPECT_NE(log_error.find((out / "log.json").string() + ": file"), std::string::npos) << unwritable.err;
  EXPECT_EQ(readText(out / "log.json"), log_before);
}

TEST_F(Apps, MainProgramAGroundTruthThatCannotBeAlignedStillGetsEveryOutput) {
  // A ground truth of two poses: the keyframes cannot be aligned with it (three needed). The
  // error is one line and the exit status 2, and every output of the run is written anyway,
  // summary.json with the reason.
  const fs::path seq = synthDrive("--frames 12");
  ASSERT_FALSE(HasFailure());
  const fs::path gt = dir_ / "two_poses_tum.txt";
  std::ofstream(gt) << "0 0 0 0 0 0 0 1\n0.1 0 0 1 0 0 0 1\n";
  const fs::path out = dir_ / "out";
  const auto r = runCommand((kBin / "cnnsvo").string() + " " + seq.string() + " --sync --ground-truth " +
                                gt.string() + " --out " + out.string(), dir_);
  EXPECT_EQ(r.exit_code, 2) << r.err;
  const std::string last_line = r.err.substr(r.err.rfind("cnnsvo: error: "));
  EXPECT_EQ(countLines(last_line), 1) << r.err;
  EXPECT_NE(last_line.find("at least 3"), std::string::npos) << r.err;
  for (const char* f : {"frames_kitti.txt", "keyframes_tum.txt", "map.ply", "log.json", "trajectory.png"})
    EXPECT_TRUE(fs::exists(out / f)) << f;
  std::ifstream summary_in(out / "summary.json");
  const json summary = json::parse(summary_in);
  EXPECT_NE(summary["evaluation_error"].get<std::string>().find("at least 3"), std::string::npos);
  EXPECT_FALSE(summary.contains("keyframe_ate_rmse"));
  EXPECT_EQ(summary["frames"].get<int>(), 12);
}

TEST_F(Apps, MainProgramSaysSoWhenTheFirstMapNeverGetsGoing) {
  // At 768x256 the rendered curves drive gives its first keyframe about 130 points; 1 m on, fewer
  // than the 120 that CNN-SVO's first map needs stay in view, and the map starts again from each
  // frame (measured: 25 times in 40 frames, 1 keyframe). The run must say so: a warning, the
  // restarts in log.json and summary.json, and why there is no ATE.
  const fs::path out = dir_ / "out";
  const auto r = runCommand((kBin / "cnnsvo").string() + " --builtin-size 768x256 --builtin-frames 40 --sync --cache-dir " +
                                (dir_ / "cache").string() + " --out " + out.string(),
                            dir_);
  ASSERT_EQ(r.exit_code, 0) << r.err;
  EXPECT_NE(r.err.find("cnnsvo: warning: no map: 1 keyframe(s) after 40 frames; the first map was started again on "),
            std::string::npos) << r.err;
  EXPECT_NE(r.out.find("the first map was started again "), std::string::npos) << r.out;
  std::ifstream log_in(out / "log.json");
  const json log = json::parse(log_in);
  ASSERT_GE(log.at("initialisation_restarts").size(), 10u);
  EXPECT_LT(log.at("initialisation_restarts").front().get<int>(), log.at("initialisation_restarts").back().get<int>());
  std::ifstream summary_in(out / "summary.json");
  const json summary = json::parse(summary_in);
  EXPECT_EQ(summary.at("initialisation_restarts").get<size_t>(), log.at("initialisation_restarts").size());
  EXPECT_EQ(summary.at("keyframes").get<int>(), 1);
  EXPECT_FALSE(summary.contains("keyframe_ate_rmse"));
  EXPECT_EQ(summary.at("evaluation_skipped"), "1 keyframe(s): the Sim3 alignment needs at least 3");
}

TEST_F(Apps, MainProgramWarnsWhenMostSeedsFindNoDepthInTheirPrior) {
  // Depth maps (--depth files) that are missing (NaN) on all but the left tenth of the image
  // after the first map's two frames: most seeds take the SVO prior one by one, which the run
  // survives but the user must hear of. With the whole maps, no warning.
  const fs::path seq = synthDrive("--frames 20");
  ASSERT_FALSE(HasFailure());
  for (const bool holes : {true, false}) {
    const fs::path maps = dir_ / (holes ? "holes" : "whole");
    fs::create_directories(maps);
    for (int i = 0; i < 20; ++i) {
      const std::string name = "depth_" + std::to_string(i) + ".npy";
      cv::Mat depth = cnnsvo::io::readNpy((seq / "depth_gt" / name).string());
      if (holes && i >= 2)
        depth.colRange(depth.cols / 10, depth.cols).setTo(std::numeric_limits<float>::quiet_NaN());
      cnnsvo::io::writeNpy((maps / name).string(), depth);
    }
    const auto r = runCommand((kBin / "cnnsvo").string() + " " + seq.string() + " --sync --depth files --depth-dir " +
                                  maps.string() + " --out " + (dir_ / "out").string(),
                              dir_);
    EXPECT_EQ(r.exit_code, 0) << r.err;
    EXPECT_EQ(r.err.find("seeds found no positive finite depth at their pixel") != std::string::npos, holes)
        << r.err;
  }
}

TEST_F(Apps, MainProgramAFailedDepthPriorAfterALossKeepsTheFramesBeforeIt) {
  // Frames 20-44 are black, so tracking is lost; at frame 45 the tracker re-seeds the map from
  // its depth prior and waits for it, but --depth files has maps for frames 0-19 only. The run
  // stops there with a one-line error naming the map, exit status 2, and the outputs of the
  // frames before it written (they were all lost once) into OUT/partial/: an earlier run's files
  // in OUT stay as they were (a stopped run once replaced them).
  const fs::path seq = synthDrive("--frames 60 --size 768x256");
  ASSERT_FALSE(HasFailure());
  const fs::path maps = dir_ / "maps";
  fs::create_directories(maps);
  for (int i = 0; i < 20; ++i)
    fs::copy_file(seq / "depth_gt" / ("depth_" + std::to_string(i) + ".npy"), maps / ("depth_" + std::to_string(i) + ".npy"));
  for (int i = 20; i < 45; ++i) {
    char name[16];
    std::snprintf(name, sizeof name, "%06d.png", i);
    cv::imwrite((seq / "image_0" / name).string(), cv::Mat(256, 768, CV_8UC1, cv::Scalar(0)));
  }
  const fs::path out = dir_ / "out";
  fs::create_directories(out);
  std::ofstream(out / "frames_kitti.txt") << "an earlier run\n";
  const auto r = runCommand((kBin / "cnnsvo").string() + " " + seq.string() + " --sync --depth files --depth-dir " +
                                maps.string() + " --out " + out.string(),
                            dir_);
  EXPECT_EQ(r.exit_code, 2) << r.err;
  const size_t error = r.err.find("cnnsvo: error: ");
  ASSERT_NE(error, std::string::npos) << r.err;
  const std::string line = r.err.substr(error, r.err.find('\n', error) - error);
  EXPECT_NE(line.find("depth map of frame "), std::string::npos) << line;
  // Named by the file it was looked for in (it named the frame's image).
  EXPECT_NE(line.find("cnnsvo: error: " + (maps / "depth_").string()), std::string::npos) << line;
  EXPECT_NE(line.find("(the run stopped there; the outputs of its first "), std::string::npos) << line;
  EXPECT_NE(line.find("are in " + (out / "partial").string() + ")"), std::string::npos) << line;
  EXPECT_EQ(readText(out / "frames_kitti.txt"), "an earlier run\n");
  EXPECT_FALSE(fs::exists(out / "log.json"));
  const int frames = countLines(readText(out / "partial" / "frames_kitti.txt"));
  EXPECT_GE(frames, 45) << r.err;
  EXPECT_LT(frames, 60) << r.err;
  std::ifstream log_in(out / "partial" / "log.json");
  const json log = json::parse(log_in);
  EXPECT_EQ(log["frames"].get<int>(), frames);
  EXPECT_NE(log["stopped_early"].get<std::string>().find("depth map of frame "), std::string::npos);
  // A complete run into the same folder writes its own files there and removes the stopped
  // run's, which could be taken for its own.
  const auto again = runCommand((kBin / "cnnsvo").string() + " " + seq.string() + " --sync --depth gt --out " +
                                    out.string(), dir_);
  ASSERT_EQ(again.exit_code, 0) << again.err;
  EXPECT_EQ(countLines(readText(out / "frames_kitti.txt")), 60);
  EXPECT_FALSE(fs::exists(out / "partial"));
}

TEST_F(Apps, MainProgramSkipsTheEvaluationOfTwoKeyframes) {
  // Four frames of the built-in drive make the first map's two keyframes: too few for a Sim3
  // alignment (three), so the run succeeds and says why there is no ATE.
  const fs::path out = dir_ / "out";
  const auto r = runCommand((kBin / "cnnsvo").string() + " --builtin-frames 4 --sync --cache-dir " +
                                (dir_ / "cache").string() + " --out " + out.string(),
                            dir_);
  ASSERT_EQ(r.exit_code, 0) << r.err;
  std::ifstream summary_in(out / "summary.json");
  const json summary = json::parse(summary_in);
  ASSERT_EQ(summary.at("keyframes").get<int>(), 2);
  EXPECT_FALSE(summary.contains("keyframe_ate_rmse"));
  EXPECT_FALSE(summary.contains("evaluation_error"));
  EXPECT_EQ(summary.at("evaluation_skipped"), "2 keyframe(s): the Sim3 alignment needs at least 3");
}

TEST_F(Apps, EvalSaysWhatItsPairsLeaveOutAndRefusesPlotsItCouldNotWrite) {
  std::string est, ref, repeated, few;
  for (int i = 0; i < 10; ++i) {
    const std::string pose = " " + std::to_string(i) + " " + std::to_string(0.1 * (i % 3)) + " " +
                             std::to_string(0.05 * (i % 2)) + " 0 0 0 1\n";
    est += std::to_string(i) + ".0" + pose;
    ref += std::to_string(i) + ".0" + pose;
    repeated += std::to_string(i == 5 ? 4 : i) + ".0" + pose;     // frame 5 stamped as frame 4
    few += std::to_string(i < 4 ? i : 100 + i) + ".0" + pose;      // six times of another run
  }
  const fs::path e = write("est.txt", est), r = write("ref.txt", ref);
  const auto dup = eval(write("repeated.txt", repeated).string() + " " + r.string() + " --align none");
  EXPECT_EQ(dup.exit_code, 0) << dup.err;
  EXPECT_NE(dup.err.find("repeated.txt: 1 pose(s) with the time of the pose before"), std::string::npos) << dup.err;
  // The estimate's side is walked (the shorter, or as long): both poses at time 4 pair with the
  // reference's pose 4, 10 pairs. As the reference, only the first of them pairs: 9.
  EXPECT_NE(dup.err.find("each pairs with the same pose as the one before it"), std::string::npos) << dup.err;
  EXPECT_NE(dup.out.find("associated 10 pairs"), std::string::npos) << dup.out;
  const auto dup_ref = eval(e.string() + " " + (dir_ / "repeated.txt").string() + " --align none");
  EXPECT_EQ(dup_ref.exit_code, 0) << dup_ref.err;
  EXPECT_NE(dup_ref.err.find("only the first of each such time is paired"), std::string::npos) << dup_ref.err;
  EXPECT_NE(dup_ref.out.find("associated 9 pairs"), std::string::npos) << dup_ref.out;
  const auto sparse = eval(write("few.txt", few).string() + " " + r.string() + " --align none");
  EXPECT_EQ(sparse.exit_code, 0) << sparse.err;
  EXPECT_NE(sparse.err.find("warning: only 4 of 10 estimated poses paired"), std::string::npos) << sparse.err;
  const auto all = eval(e.string() + " " + r.string() + " --align none");
  EXPECT_EQ(all.err.find("warning"), std::string::npos) << all.err;
  // Six of ten paired: more than half, no warning (the warning is for a format or tolerance
  // that pairs a few by chance).
  std::string most;
  for (int i = 0; i < 10; ++i)
    most += std::to_string(i < 6 ? i : 100 + i) + ".0 " + std::to_string(0.1 * (i % 3)) + " 0 0 0 0 0 1\n";
  const auto six = eval(write("most.txt", most).string() + " " + r.string() + " --align none");
  EXPECT_EQ(six.exit_code, 0) << six.err;
  EXPECT_EQ(six.err.find("warning"), std::string::npos) << six.err;
  // Times that go back, a plot that is no PNG, both plots in one file: one-line errors.
  std::string back = ref;
  std::swap(back[0], back[back.find('\n') + 1]);  // "1.0" first, then "0.0"
  for (const auto& [args, expected] : std::vector<std::pair<std::string, std::string>>{
           {write("back.txt", back).string() + " " + r.string(), "times that do not go back"},
           {e.string() + " " + r.string() + " --plot " + (dir_ / "top.jpg").string(), "a file name ending in .png"},
           {e.string() + " " + r.string() + " --plot " + (dir_ / "p.png").string() + " --error-plot " +
                (dir_ / "." / "p.png").string(), "a file other than --plot's"},
           // A plot's folder that does not exist failed after the figures were printed, naming "plot".
           {e.string() + " " + r.string() + " --json --error-plot " + (dir_ / "nowhere" / "e.png").string(),
            "--error-plot: " + (dir_ / "nowhere" / "e.png").string() + ": expected a file in an existing folder"}}) {
    const auto bad = eval(args);
    EXPECT_EQ(bad.exit_code, 2) << args;
    EXPECT_NE(bad.err.find(expected), std::string::npos) << bad.err;
    EXPECT_EQ(countLines(bad.err), 1) << bad.err;
    EXPECT_EQ(bad.out, "") << "nothing printed before the error";
  }
}

TEST_F(Apps, MainProgramBadDatasetIsAOneLineError) {
  const auto r = runCommand((kBin / "cnnsvo").string() + " " + (dir_ / "missing").string(), dir_);
  EXPECT_NE(r.exit_code, 0);
  EXPECT_NE(r.err.find("missing"), std::string::npos) << r.err;
  const auto size = runCommand((kBin / "cnnsvo").string() + " --builtin-size 0x5", dir_);
  EXPECT_NE(size.exit_code, 0);
  EXPECT_NE(size.err.find("--builtin-size"), std::string::npos) << size.err;
  // An empty name (an unset variable, quoted) ran the built-in drive.
  const auto empty = runCommand("CNNSVO_CACHE_DIR=" + (dir_ / "cache").string() + " " + (kBin / "cnnsvo").string() +
                                    " '' --out " + (dir_ / "out").string(), dir_);
  EXPECT_EQ(empty.exit_code, 2);
  EXPECT_EQ(countLines(empty.err), 1) << empty.err;
  EXPECT_NE(empty.err.find("DATASET: expected a value, found an empty one"), std::string::npos) << empty.err;
  EXPECT_FALSE(fs::exists(dir_ / "cache")) << "nothing rendered";
}

TEST_F(Apps, MainProgramRefusesTheBuiltInDrivesOptionsWithADataset) {
  // They were accepted and ignored: a run of DATASET at its own size, whatever --builtin-size said.
  fs::create_directories(dir_ / "seq");
  for (const std::string& option : std::vector<std::string>{"--builtin-size 640x240", "--builtin-frames 20", "--cache-dir " + (dir_ / "cache").string()}) {
    SCOPED_TRACE(option);
    const auto r = runCommand((kBin / "cnnsvo").string() + " " + (dir_ / "seq").string() + " " + option + " --out " +
                                  (dir_ / "out").string(), dir_);
    EXPECT_EQ(r.exit_code, 2);
    EXPECT_EQ(countLines(r.err), 1) << r.err;
    EXPECT_NE(r.err.find(option.substr(0, option.find(' '))), std::string::npos) << r.err;
    EXPECT_NE(r.err.find("DATASET"), std::string::npos) << r.err;
  }
  EXPECT_FALSE(fs::exists(dir_ / "cache"));
}

TEST_F(Apps, SuiteTablesWithFailuresAndSkippedSequences) {
  // Two tiny drives, both priors, two synchronous runs each: a clean one, and one that goes blank
  // for its last frames (tracking lost at the end: X), plus a sequence whose file is missing.
  const auto suite = write("suite.yaml",
                           "runs: 2\n"
                           "sync: true\n"
                           "size: 1241x376\n"
                           "sequences:\n"
                           "  - name: curves\n"
                           "    path: curves\n"
                           "    frames: 30\n"
                           "  - name: goes-blank\n"
                           "    path: straight\n"
                           "    frames: 30\n"
                           "    faults: \"blank:24-29\"\n"
                           "  - name: not-there\n"
                           "    trajectory: no_such_poses.txt\n"
                           "    frames: 30\n");
  // An earlier suite's outputs in the folder: the plot of the sequence now skipped, a fifth run
  // of a sequence now run twice, and a file of no sequence.
  fs::create_directories(dir_ / "out" / "runs" / "curves-svo-5");
  fs::create_directories(dir_ / "out" / "runs" / "not-there-cnn-1");
  for (const char* name : {"not-there.png", "not-there_errors.png", "notes.txt"}) std::ofstream(dir_ / "out" / name) << "earlier";
  const auto r = runCommand((kBin / "cnnsvo-suite").string() + " " + suite.string() + " --json --cache-dir " +
                                (dir_ / "cache").string() + " --out " + (dir_ / "out").string() +
                                " --data-dir " + dir_.string(),
                            dir_);
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const json j = json::parse(r.out);
  ASSERT_EQ(j["results"].size(), 8u);  // 2 drives x 2 priors x 2 runs
  EXPECT_TRUE(j["skipped"].contains("not-there"));
  std::map<std::string, std::vector<json>> by_cell;
  for (const auto& run : j["results"])
    by_cell[run["sequence"].get<std::string>() + "/" + run["prior"].get<std::string>()].push_back(run);
  for (const auto& [key, runs] : by_cell) {
    ASSERT_EQ(runs.size(), 2u) << key;
    // Synchronous runs repeat exactly.
    EXPECT_EQ(runs[0]["keyframe_ate_rmse"], runs[1]["keyframe_ate_rmse"]) << key;
    EXPECT_EQ(runs[0]["failed"], runs[1]["failed"]) << key;
  }
  // The CNN prior on the clean drive: measured ATE 0.003 m, scale 0.934 (the simulated network's
  // 8 % error). The SVO prior's run there lost a frame and took scale 1.37 (the weakness the
  // paper's prior addresses), so only its presence is checked.
  const json& cnn_clean = by_cell["curves/cnn"][0];
  EXPECT_LT(cnn_clean["keyframe_ate_rmse"].get<double>(), 0.3) << "under 1 % of the 29 m";
  EXPECT_NEAR(cnn_clean["scale"].get<double>(), 0.93, 0.05);
  // Without scale correction the network's scale error shows (Sim3 can only fit better).
  EXPECT_GT(cnn_clean["keyframe_ate_rmse_se3"].get<double>(), 5 * cnn_clean["keyframe_ate_rmse"].get<double>());
  for (const char* prior : {"cnn", "svo"}) {
    const json& clean = by_cell[std::string("curves/") + prior][0];
    EXPECT_FALSE(clean["failed"].get<bool>()) << clean.dump();
    EXPECT_TRUE(clean["keyframe_ate_rmse"].is_number()) << clean.dump();
    EXPECT_GT(clean["tracking_ms_median"].get<double>(), 0.0);
    EXPECT_GT(clean["inference_ms_median"].get<double>(), 0.0);
    const json& blank = by_cell[std::string("goes-blank/") + prior][0];
    EXPECT_TRUE(blank["failed"].get<bool>()) << blank.dump();
    EXPECT_EQ(blank["why"], "lost at the end");
  }
  // The markdown tables: Table II and IV rows, X for the failed drive, "skipped" for the missing.
  const std::string md = readText(dir_ / "out" / "suite.md");
  EXPECT_NE(md.find("Table II form"), std::string::npos) << md;
  EXPECT_NE(md.find("Table IV form"), std::string::npos) << md;
  EXPECT_NE(md.find("| goes-blank | X | X |"), std::string::npos) << md;
  EXPECT_NE(md.find("| not-there | skipped | skipped |"), std::string::npos) << md;
  EXPECT_NE(md.find("| cnn |"), std::string::npos) << "runtime row";
  // Both drives have the same prior source: said once, not once per sequence.
  EXPECT_NE(md.find("Depth prior of every sequence: "), std::string::npos) << md;
  EXPECT_EQ(md.find("Depth prior per sequence"), std::string::npos) << md;
  EXPECT_TRUE(fs::exists(dir_ / "out" / "curves.png"));
  EXPECT_TRUE(fs::exists(dir_ / "out" / "curves_errors.png"));
  // The drive that goes blank has its faulted frames marked with amber crosses; the clean one not.
  EXPECT_GT(amberPixels(dir_ / "out" / "goes-blank.png"), 100);
  EXPECT_EQ(amberPixels(dir_ / "out" / "curves.png"), 0);
  EXPECT_TRUE(fs::exists(dir_ / "out" / "runs" / "curves-svo-2" / "keyframes_tum.txt"));
  // What the tables no longer hold is gone; what no sequence names stays.
  EXPECT_FALSE(fs::exists(dir_ / "out" / "runs" / "curves-svo-5"));
  EXPECT_FALSE(fs::exists(dir_ / "out" / "runs" / "not-there-cnn-1"));
  EXPECT_FALSE(fs::exists(dir_ / "out" / "not-there.png"));
  EXPECT_FALSE(fs::exists(dir_ / "out" / "not-there_errors.png"));
  EXPECT_EQ(readText(dir_ / "out" / "notes.txt"), "earlier");
  EXPECT_NE(r.err.find("warning: 1 of 3 sequences skipped for a missing file, the first: not-there: "), std::string::npos)
      << r.err;
}

TEST_F(Apps, ASuiteWhoseEverySequenceIsSkippedIsAnErrorThatLeavesTheEarlierSuite) {
  // A wrong --data-dir leaves every trajectory missing: exit status 2 before anything is
  // written, so an earlier suite's tables, plots and runs in --out stay (they were rewritten
  // to say "skipped" and its runs removed); a dry run says the same.
  const auto suite = write("suite.yaml",
                           "runs: 1\n"
                           "sequences:\n"
                           "  - name: zeta\n"
                           "    trajectory: kitti_gt/00.txt\n"
                           "    frames: 30\n"
                           "  - name: alpha\n"
                           "    trajectory: kitti_gt/05.txt\n"
                           "    frames: 30\n");
  const fs::path out = dir_ / "out";
  fs::create_directories(out / "runs" / "alpha-cnn-1");
  write("out/suite.md", "an earlier suite");
  write("out/alpha.png", "an earlier plot");
  write("out/runs/alpha-cnn-1/keyframes_tum.txt", "an earlier run");
  for (const std::string extra : {"", " --dry-run"}) {
    const auto r = runCommand((kBin / "cnnsvo-suite").string() + " " + suite.string() + " --out " + out.string() +
                                  " --data-dir " + (dir_ / "nowhere").string() + extra,
                              dir_);
    EXPECT_EQ(r.exit_code, 2) << extra << ": " << r.err;
    // "The first" in the suite's order, not the name's.
    EXPECT_NE(r.err.find("error: every sequence would be skipped for a missing file, the first: zeta: "),
              std::string::npos)
        << r.err;
    EXPECT_NE(r.err.find("nowhere"), std::string::npos) << r.err;
    EXPECT_EQ(readText(out / "suite.md"), "an earlier suite");
    EXPECT_EQ(readText(out / "alpha.png"), "an earlier plot");
    EXPECT_EQ(readText(out / "runs" / "alpha-cnn-1" / "keyframes_tum.txt"), "an earlier run");
    EXPECT_FALSE(fs::exists(out / "suite.json"));
  }
}

TEST_F(Apps, AFolderGivenForAFileIsAOneLineErrorNamingIt) {
  // Read as a file, a folder failed with the stream's "basic_filebuf::underflow error reading the
  // file: Is a directory", naming neither the file nor the option.
  const fs::path folder = dir_ / "a_folder";
  fs::create_directories(folder);
  const std::string image = (kData / "images" / "kitti06-12.png").string();
  for (const std::string& cmd : std::vector<std::string>{
           "cnnsvo --config " + folder.string(), "cnnsvo-bench-tracking --config " + folder.string(),
        "cnnsvo-convergence --config " + folder.string(), "cnnsvo-suite " + folder.string(),
        "cnnsvo-depth " + image + " --cpu --weights " + folder.string() + " -o " + (dir_ / "x").string(),
        "cnnsvo-depth " + image + " --cpu --random-weights 1 --camera " + folder.string() + " -o " +
            (dir_ / "x").string()}) {
    const auto r = runCommand((kBin / cmd).string(), dir_);
    EXPECT_EQ(r.exit_code, 2) << cmd;
    EXPECT_EQ(countLines(r.err), 1) << cmd << ": " << r.err;
    EXPECT_NE(r.err.find(folder.string() + ": "), std::string::npos) << cmd << ": " << r.err;
    EXPECT_NE(r.err.find("found a folder"), std::string::npos) << cmd << ": " << r.err;
  }
}

TEST_F(Apps, CommandLineErrorsAreOneLineWithExitStatus2) {
  // Each command's only fault is its last option, which the message must name.
  for (const auto& [cmd, option] :
       {std::pair<std::string, std::string>{"cnnsvo-eval a.txt b.txt --frobnicate", "--frobnicate"},
        {"cnnsvo-bench-mapping --points abc", "--points"},
        {"cnnsvo --depth magic", "--depth"},
        {"cnnsvo-depth x.png --resize cubic -o y", "--resize"},
        {"cnnsvo-suite --runs", "--runs"},
        // An empty value meant "not given": no plot, no config, and exit status 0.
        {"cnnsvo-convergence --frames 3 --plot ''", "--plot"},
        {"cnnsvo-bench-tracking --frames 3 --config ''", "--config"},
        {"cnnsvo-eval '' b.txt", "ESTIMATE"}}) {
    const auto r = runCommand((kBin / cmd).string(), dir_);
    EXPECT_EQ(r.exit_code, 2) << cmd;
    EXPECT_EQ(std::count(r.err.begin(), r.err.end(), '\n'), 1) << cmd << ": " << r.err;
    EXPECT_EQ(r.err.rfind(cmd.substr(0, cmd.find(' ')) + ": error: ", 0), 0u) << r.err;
    EXPECT_NE(r.err.find(option), std::string::npos) << cmd << ": " << r.err;
  }
  const auto help = runCommand((kBin / "cnnsvo-eval").string() + " --help", dir_);
  EXPECT_EQ(help.exit_code, 0);
  EXPECT_NE(help.out.find("--kitti-segments"), std::string::npos);
}

TEST_F(Apps, OptionValuesThatCannotWorkAreRefusedBeforeAnythingIsWritten) {
  const fs::path seq = synthDrive("--frames 12");
  ASSERT_FALSE(HasFailure());
  const auto refused = [&](const std::string& cmd, const std::string& option) {
    const auto r = runCommand((kBin / cmd).string(), dir_);
    EXPECT_EQ(r.exit_code, 2) << cmd << ": " << r.err;
    EXPECT_NE(r.err.find(option), std::string::npos) << cmd << ": " << r.err;
    EXPECT_EQ(countLines(r.err), 1) << cmd << ": " << r.err;
  };
  // A dataset run of no frames reported a 0 ms median as a success.
  refused("cnnsvo-bench-tracking " + seq.string() + " --frames 0", "--frames");
  refused("cnnsvo-bench-tracking --first 3 --frames 5", "--first");  // needs --trajectory
  // Options a run would not use: a rendered drive's with a DATASET, a prior without the mapping,
  // more frames than the dataset has.
  refused("cnnsvo-bench-tracking " + seq.string() + " --size 640x192", "--size");
  refused("cnnsvo-bench-tracking --prior svo --frames 5", "--prior");
  refused("cnnsvo-bench-tracking " + seq.string() + " --frames 40", "at most the 12 frames");
  refused("cnnsvo-convergence " + seq.string() + " --path straight", "--path");
  refused("cnnsvo-convergence " + seq.string() + " --frames 40", "at most the 12 frames");
  // Read back as KITTI (cropped to a multiple of 16) an 8 px drive had no width left, and the
  // error named the cache's calib.txt.
  refused("cnnsvo --builtin-size 8x8 --builtin-frames 3 --sync --cache-dir " + (dir_ / "cache").string() +
              " --out " + (dir_ / "tiny").string(), "--builtin-size");
  // A drive whose grid cannot hold the first map's features is refused before it is rendered
  // (300 frames were rendered into the cache first).
  refused("cnnsvo --builtin-size 64x64 --cache-dir " + (dir_ / "cache64").string() + " --out " + (dir_ / "tiny").string(),
          "grid_size");
  EXPECT_FALSE(fs::exists(dir_ / "cache64"));
  // A --config grid too coarse for the drive's images: the error names the file and the set
  // under it (it said "VO parameters", which the user never wrote).
  const fs::path coarse = write("coarse.yaml", "grid_size: 200\n");
  refused("cnnsvo " + seq.string() + " --sync --config " + coarse.string() + " --out " + (dir_ / "coarse").string(),
          coarse.string() + " (over parameter set cnnsvo): grid_size / init_min_tracked: expected");
  refused("cnnsvo " + seq.string() + " --sync --params svo --out " + (dir_ / "coarse").string() + " --config " +
              coarse.string(),
          coarse.string() + " (over parameter set svo): grid_size");
  // A config, camera or suite file that never ends (/dev/zero) was read until memory ran out.
  refused("cnnsvo " + seq.string() + " --sync --config /dev/zero --out " + (dir_ / "zero").string(),
          "/dev/zero: size: expected a readable YAML file of at most 16 MiB");
  refused("cnnsvo " + seq.string() + " --sync --camera /dev/zero --out " + (dir_ / "zero").string(),
          "/dev/zero: size: expected a readable camera YAML file of at most 16 MiB");
  refused("cnnsvo-suite /dev/zero --dry-run", "/dev/zero: size: expected a readable suite YAML file of at most 16 MiB");
  // Network options where the depth prior is no network (here the simulated one) went unused.
  refused("cnnsvo " + seq.string() + " --sync --weights " + (dir_ / "w.safetensors").string() + " --out " +
              (dir_ / "unused").string(), "--weights");
  refused("cnnsvo " + seq.string() + " --sync --depth gt --device 0 --out " + (dir_ / "unused").string(), "--device");
  refused("cnnsvo " + seq.string() + " --sync --net-size 512x256 --out " + (dir_ / "unused").string(), "--net-size");
  refused("cnnsvo " + seq.string() + " --sync --flip --out " + (dir_ / "unused").string(), "--flip");
  refused("cnnsvo " + seq.string() + " --sync --depth gt --depth-dir " + (seq / "depth_gt").string() + " --out " +
              (dir_ / "unused").string(), "--depth-dir");
  // The options are checked before frame 0 is read: a depth folder of the wrong maps was
  // reported for its sizes, not refused for being unused.
  fs::create_directories(dir_ / "small_depth");
  cnnsvo::io::writeNpy((dir_ / "small_depth" / "depth_0.npy").string(), cv::Mat(4, 4, CV_32FC1, cv::Scalar(5.0f)));
  refused("cnnsvo " + seq.string() + " --sync --depth gt --depth-dir " + (dir_ / "small_depth").string() + " --out " +
              (dir_ / "unused").string(), "--depth-dir: expected --depth files");
  refused("cnnsvo " + seq.string() + " --sync --prior cnn --init klt --out " + (dir_ / "unused").string(),
          "--init: klt: expected --prior svo");
  refused("cnnsvo " + seq.string() + " --sync --depth cpu --random-weights 1 --net-size 100x64 --out " +
              (dir_ / "unused").string(), "--net-size: 100x64: expected positive multiples of 64");
  refused("cnnsvo-bench-depth --size 100x64", "--size: 100x64");
  // No depth prior where the run needs one: the CNN prior, the depth initialisation.
  refused("cnnsvo " + seq.string() + " --sync --depth none --out " + (dir_ / "unused").string(), "--depth");
  refused("cnnsvo " + seq.string() + " --sync --depth none --prior svo --out " + (dir_ / "unused").string(), "--depth");
  // The renderer refused supersampling 0 only after the output folder was half written.
  refused("cnnsvo-synth --supersampling 0 --frames 2 --size 64x32 --out " + (dir_ / "half").string(), "--supersampling");
  EXPECT_FALSE(fs::exists(dir_ / "half"));
  // A folder as the output stem wrote hidden files (.npy) into it.
  fs::create_directories(dir_ / "outdir");
  refused("cnnsvo-depth " + (seq / "image_0" / "000000.png").string() + " --cpu --random-weights 1 --net-size 128x64 -o " +
              (dir_ / "outdir").string() + "/",
          "not a folder");
  // Refused before the built-in drive is rendered (each once cost a render of the drive first).
  for (const auto& [args, option] : {std::pair<std::string, std::string>{"--builtin-frames 1", "--builtin-frames"},
                                     {"--net-size 512x256abc", "--net-size"},
                                     {"--playback-rate 0.0001", "--playback-rate: 0.0001"}}) {
    refused("cnnsvo " + args + " --builtin-size 640x192 --cache-dir " + (dir_ / "cache_early").string() +
                " --out " + (dir_ / "unused").string(),
            option);
    EXPECT_FALSE(fs::exists(dir_ / "cache_early")) << args;
  }
  // The CPU twin runs on no Vulkan device: a device index would go unused.
  refused("cnnsvo " + seq.string() + " --sync --depth cpu --random-weights 1 --net-size 128x64 --device 0 --out " +
              (dir_ / "unused").string(),
          "--device");
  // cnnsvo-eval's tolerance, cnnsvo-depth's output folder, cnnsvo-synth's supersampling and an
  // output folder holding a file (left as it was).
  fs::copy_file(seq / "poses.txt", dir_ / "other_poses.txt");
  refused("cnnsvo-eval " + (seq / "poses.txt").string() + " " + (dir_ / "other_poses.txt").string() + " --max-diff -1",
          "--max-diff");
  // A unit without its delta was ignored.
  refused("cnnsvo-eval " + (seq / "poses.txt").string() + " " + (dir_ / "other_poses.txt").string() + " --rpe-unit m",
          "--rpe-unit: m: expected --rpe-delta with it");
  refused("cnnsvo-depth " + (seq / "image_0" / "000000.png").string() + " --cpu --random-weights 1 --net-size 128x64 -o " +
              (dir_ / "missing" / "stem").string(),
          "existing folder");
  refused("cnnsvo-synth --supersampling 9 --frames 2 --size 64x32 --out " + (dir_ / "ssaa").string(), "--supersampling");
  EXPECT_FALSE(fs::exists(dir_ / "ssaa"));
  // An infinite noise wrote black images; a sigma past the grey range is no camera's either.
  for (const std::string noise : {"inf", "256"})
    refused("cnnsvo-synth --noise " + noise + " --frames 2 --size 64x32 --out " + (dir_ / "noisy").string(), "--noise");
  EXPECT_FALSE(fs::exists(dir_ / "noisy"));
  // Two billion points ran out of memory with a bare "std::bad_alloc".
  refused("cnnsvo-bench-mapping --points 1000001", "--points: 1000001: expected 10 to 1000000");
  // Out of memory still (400 MB of address space for a million points) says so.
  const auto oom = runCommand("ulimit -v 400000; " + (kBin / "cnnsvo-bench-mapping").string() +
                                  " --points 1000000 --runs 1", dir_);
  EXPECT_EQ(oom.exit_code, 2);
  EXPECT_EQ(countLines(oom.err), 1) << oom.err;
  EXPECT_NE(oom.err.find("cnnsvo-bench-mapping: error: out of memory (std::bad_alloc)"), std::string::npos) << oom.err;
  fs::create_directories(dir_ / "holds");
  std::ofstream(dir_ / "holds" / "notes.txt") << "keep";
  refused("cnnsvo-synth --frames 2 --size 64x32 --out " + (dir_ / "holds").string(), "a new or empty folder");
  EXPECT_EQ(readText(dir_ / "holds" / "notes.txt"), "keep");
  // A suite of two sequences of one name (their outputs would share a folder), or of 9 frames.
  const auto dup = write("dup.yaml", "runs: 1\nsequences:\n  - name: a\n    path: straight\n    frames: 20\n"
                                     "  - name: a\n    path: curves\n    frames: 20\n");
  refused("cnnsvo-suite " + dup.string() + " --dry-run", "a name used once");
  const auto short_suite = write("short.yaml", "runs: 1\nsequences:\n  - name: a\n    path: straight\n    frames: 9\n");
  refused("cnnsvo-suite " + short_suite.string() + " --dry-run", "at least 10 frames");
  // A depth/ folder without some frame's map mixed the network's priors with simulated ones.
  fs::create_directories(seq / "depth");
  fs::copy_file(seq / "depth_gt" / "depth_0.npy", seq / "depth" / "depth_0.npy");  // frame 0's only
  refused("cnnsvo-bench-tracking " + seq.string() + " --frames 12 --mapping", "depth prior");
}

TEST_F(Apps, SynthRefusesBenchOptionsWithoutBench) {
  // They were ignored: a sequence was written, with no JSON and the given frame count unused.
  for (const auto& [args, option] : std::vector<std::pair<std::string, std::string>>{
           {"--json", "--json"}, {"--bench-frames 3", "--bench-frames"}}) {
    const fs::path out = dir_ / "seq";
    const auto r = runCommand((kBin / "cnnsvo-synth").string() + " --frames 1 --size 480x144 --out " +
                                  out.string() + " " + args, dir_);
    EXPECT_EQ(r.exit_code, 2) << args;
    EXPECT_EQ(countLines(r.err), 1) << r.err;
    EXPECT_NE(r.err.find(option), std::string::npos) << r.err;
    EXPECT_NE(r.err.find("--bench"), std::string::npos) << r.err;
    EXPECT_FALSE(fs::exists(out)) << "nothing written";
  }
}

TEST_F(Apps, SynthInterruptedRemovesItsPartialSequence) {
  // Killed by Ctrl-C, it left times.txt and poses.txt for all its frames beside the few images
  // written, and a retry into the folder was refused.
  const fs::path out = dir_ / "made" / "seq";
  const auto r = interruptOnceStderrShows(
      (kBin / "cnnsvo-synth").string() + " --frames 300 --size 480x144 --out " + out.string(), "(10 %)");
  EXPECT_EQ(r.exit_code, 130) << r.err;
  EXPECT_NE(r.err.find("interrupted by SIGINT (the partial sequence in " + out.string() + " was removed)"),
            std::string::npos) << r.err;
  EXPECT_FALSE(fs::exists(dir_ / "made")) << "with the folders made for it";
}

TEST_F(Apps, SynthRefusesALinkToNothingAndKeepsIt) {
  // A dangling link and a loop of links: the write failed, and its clean-up removed the link.
  fs::create_symlink(dir_ / "nowhere", dir_ / "dangling");
  fs::create_symlink(dir_ / "loop_b", dir_ / "loop_a");
  fs::create_symlink(dir_ / "loop_a", dir_ / "loop_b");
  // As the folder, as the folder with a slash, or as a folder above it.
  for (const std::string name : {"dangling", "loop_a"})
    for (const std::string below : {"", "/", "/seq"}) {
      const fs::path link = dir_ / name;
      const std::string out = link.string() + below;
      const auto r = runCommand((kBin / "cnnsvo-synth").string() + " --frames 2 --size 64x32 --out " + out, dir_);
      EXPECT_EQ(r.exit_code, 2) << r.err;
      EXPECT_EQ(countLines(r.err), 1) << r.err;
      EXPECT_NE(r.err.find("--out: " + out + ": expected a folder (" + link.string() + " is a symbolic link to nothing"),
                std::string::npos) << r.err;
      EXPECT_TRUE(fs::is_symlink(fs::symlink_status(link))) << out << ": the link kept";
    }
}

TEST_F(Apps, SynthRemovesAPartialSequenceWhenAWriteFails) {
  // A write that fails part-way (here: files limited to 200 blocks, 100 or 200 KiB as sh or
  // bash counts them, a depth map of 480x144 floats 276 KB) left calib.txt, poses.txt and frame
  // 0 behind, and a retry into the folder was refused. A new folder goes with the folders the
  // run made for it; an empty one stays, empty.
  for (const bool existed : {false, true}) {
    const fs::path out = existed ? dir_ / "empty" : dir_ / "made" / "for" / "it";
    if (existed) fs::create_directories(out);
    const auto r = runCommand("trap '' XFSZ; ulimit -f 200; " + (kBin / "cnnsvo-synth").string() +
                                  " --frames 3 --size 480x144 --out " + out.string(), dir_);
    EXPECT_EQ(r.exit_code, 2) << r.err;
    EXPECT_NE(r.err.find("(the partial sequence in " + out.string() + " was removed)"), std::string::npos) << r.err;
    EXPECT_EQ(countLines(r.err.substr(r.err.find("cnnsvo-synth: error"))), 1) << r.err;
    EXPECT_EQ(fs::exists(out), existed) << "the folder as it was";
    EXPECT_FALSE(fs::exists(dir_ / "made")) << "with the folders made for it";
    if (existed) {
      EXPECT_TRUE(fs::is_empty(out));
    }
  }
}

TEST_F(Apps, AFolderOfDepthMapsWithoutTheFirstFramesNamesTheFile) {
  // It said "expected depth maps (SEQ/depth/ or --depth-dir)", though the folder was there.
  const fs::path seq = synthDrive("--frames 3 --size 480x144");
  ASSERT_FALSE(HasFailure());
  fs::copy(seq / "depth_gt", seq / "depth");
  fs::remove(seq / "depth" / "depth_0.npy");
  const auto r = runCommand((kBin / "cnnsvo").string() + " " + seq.string() + " --depth files --sync --out " +
                                (dir_ / "out").string(), dir_);
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_EQ(countLines(r.err), 1) << r.err;
  EXPECT_NE(r.err.find((seq / "depth" / "depth_0.npy").string() + " (or " + (seq / "depth" / "000000.png").string() +
                       "): depth: expected the first frame's depth map for --depth files"),
            std::string::npos) << r.err;
}

TEST_F(Apps, MainProgramNamesTheGroundTruthItCouldNotEvaluateAgainst) {
  // A ground truth covering only the first 3 frames: the run's outputs are written, and the end
  // says which file could not score the keyframes (it named no file).
  const fs::path seq = synthDrive("--frames 12");
  ASSERT_FALSE(HasFailure());
  std::ifstream times_in(seq / "times.txt");
  std::string tum;
  for (int i = 0; i < 3; ++i) {
    double t = 0;
    times_in >> t;
    tum += std::to_string(t) + " 0 0 " + std::to_string(0.1 * i) + " 0 0 0 1\n";
  }
  const fs::path gt = write("short_gt.txt", tum);
  const auto r = runCommand((kBin / "cnnsvo").string() + " " + seq.string() + " --depth gt --sync --ground-truth " +
                                gt.string() + " --out " + (dir_ / "out").string(), dir_);
  EXPECT_EQ(r.exit_code, 2) << r.err;
  EXPECT_NE(r.err.find("keyframes not evaluated against " + gt.string() + ": "), std::string::npos) << r.err;
  EXPECT_TRUE(fs::exists(dir_ / "out" / "keyframes_tum.txt"));
}

TEST_F(Apps, AResultThatCannotBeWrittenToStandardOutputIsAnError) {
  // `--json > /dev/full` exited 0 with nothing written: a script took it for a result.
  if (!fs::exists("/dev/full")) GTEST_SKIP() << "no /dev/full";
  const std::string gt = (kData / "kitti_gt" / "00.txt").string();
  for (const std::string& cmd : {"cnnsvo-eval " + gt + " " + gt + " --json", std::string("cnnsvo-bench-mapping --runs 1 --points 100 --json")}) {
    const auto full = runCommand((kBin / cmd).string() + " > /dev/full", dir_);
    EXPECT_EQ(full.exit_code, 2) << cmd << ": " << full.err;
    EXPECT_NE(full.err.find(": error: standard output: expected a complete write"), std::string::npos) << cmd << ": " << full.err;
    const auto fine = runCommand((kBin / cmd).string(), dir_);
    EXPECT_EQ(fine.exit_code, 0) << cmd << ": " << fine.err;
  }
}

TEST_F(Apps, AnOutputThatWouldReplaceAnInputIsRefusedAndTheInputKept) {
  // Each once exited 0 and replaced its input: the ground truth by the estimate, the image by
  // its depth colour map, the reference by a plot, the checkpoint by its conversion; and PNG
  // outputs among a folder's images became frames that broke the next run.
  const fs::path seq = synthDrive("--frames 3 --size 480x144");
  ASSERT_FALSE(HasFailure());
  const auto refusedKeeping = [&](const std::string& cmd, const std::string& message, const fs::path& input) {
    const std::string before = readText(input);
    const auto r = runCommand((kBin / cmd).string(), dir_);
    EXPECT_EQ(r.exit_code, 2) << cmd << ": " << r.err;
    EXPECT_EQ(countLines(r.err), 1) << cmd << ": " << r.err;
    EXPECT_NE(r.err.find(message), std::string::npos) << cmd << ": " << r.err;
    EXPECT_EQ(readText(input), before) << input;
  };
  const fs::path out = dir_ / "out";
  fs::create_directories(out);
  fs::copy_file(seq / "poses.txt", out / "frames_kitti.txt");
  refusedKeeping("cnnsvo " + seq.string() + " --depth gt --sync --ground-truth " + (out / "frames_kitti.txt").string() +
                     " --out " + out.string(),
                 "--out frames_kitti.txt: " + (out / "frames_kitti.txt").string() +
                     ": expected a file other than --ground-truth's (the run would overwrite its input)",
                 out / "frames_kitti.txt");
  // A link names the same file.
  fs::create_symlink(seq / "poses.txt", out / "frames_tum.txt");
  refusedKeeping("cnnsvo " + seq.string() + " --depth gt --sync --ground-truth " + (seq / "poses.txt").string() +
                     " --out " + out.string(),
                 "--out frames_tum.txt", seq / "poses.txt");
  fs::remove(out / "frames_tum.txt");
  const fs::path folder = dir_ / "images";
  fs::create_directories(folder);
  for (int i = 0; i < 3; ++i) fs::copy_file(seq / "image_0" / cv::format("%06d.png", i), folder / cv::format("%06d.png", i));
  const fs::path camera = write("camera.yaml", "cam_model: Pinhole\ncam_width: 480\ncam_height: 144\ncam_fx: 450\n"
                                               "cam_fy: 450\ncam_cx: 240\ncam_cy: 72\n");
  refusedKeeping("cnnsvo " + folder.string() + " --format folder --camera " + camera.string() +
                     " --prior svo --init klt --sync --out " + folder.string(),
                 "--out: " + folder.string() + ": expected a folder other than the images'", folder / "000000.png");
  EXPECT_FALSE(fs::exists(folder / "trajectory.png"));
  // cnnsvo-depth: STEM_color.png is the image.
  const fs::path image = dir_ / "d_color.png";
  fs::copy_file(seq / "image_0" / "000000.png", image);
  refusedKeeping("cnnsvo-depth " + image.string() + " --cpu --random-weights 1 --net-size 128x64 -o " + (dir_ / "d").string(),
                 "--out d_color.png: " + image.string() + ": expected a file other than IMAGE's", image);
  // cnnsvo-eval: a plot onto the reference (named .png), or onto the estimate through a link.
  const fs::path ref = dir_ / "ref.png";
  fs::copy_file(seq / "poses.txt", ref);
  refusedKeeping("cnnsvo-eval " + (seq / "poses.txt").string() + " " + ref.string() + " --ref-format kitti --plot " +
                     ref.string(),
                 "--plot: " + ref.string() + ": expected a file other than REFERENCE's", ref);
  fs::create_symlink(seq / "poses.txt", dir_ / "est.png");
  refusedKeeping("cnnsvo-eval " + (seq / "poses.txt").string() + " " + ref.string() + " --ref-format kitti --error-plot " +
                     (dir_ / "est.png").string(),
                 "--error-plot", seq / "poses.txt");
  // cnnsvo-convert: the output is the frozen graph it reads (refused before the graph is parsed).
  const fs::path graph = write("model.pb", "not a graph, but the user's file");
  refusedKeeping("cnnsvo-convert " + graph.string() + " -o " + graph.string(),
                 "--output: " + graph.string() + ": expected a file other than INPUT's", graph);
  // cnnsvo-convergence: a plot onto one of its dataset's frames, or through a link onto its
  // --config (refused before the experiment).
  refusedKeeping("cnnsvo-convergence " + seq.string() + " --plot " + (seq / "image_0" / "000001.png").string(),
                 "--plot: " + (seq / "image_0" / "000001.png").string() + ": expected a file outside DATASET " +
                     seq.string(),
                 seq / "image_0" / "000001.png");
  const fs::path config = write("params.yaml", "max_n_kfs: 8\n");
  fs::create_symlink(config, dir_ / "params.png");
  refusedKeeping("cnnsvo-convergence --frames 20 --size 320x96 --config " + config.string() + " --plot " +
                     (dir_ / "params.png").string(),
                 "--plot: " + (dir_ / "params.png").string() + ": expected a file other than --config's", config);
  // cnnsvo-suite: its tables onto the suite file (YAML reads JSON), its plots among a folder
  // sequence's images.
  fs::create_directories(dir_ / "suite_out");
  const fs::path suite_json = write("suite_out/suite.json", "{\"runs\": 1, \"sequences\": [{\"name\": \"c\", "
                                                            "\"path\": \"curves\", \"frames\": 20}]}\n");
  refusedKeeping("cnnsvo-suite " + suite_json.string() + " --out " + (dir_ / "suite_out").string(),
                 "--out suite.json: " + suite_json.string() + ": expected a file other than SUITE's", suite_json);
  const fs::path folder_suite = write("folder_suite.yaml", "runs: 1\npriors: [svo]\ninit: klt\nsequences:\n"
                                                           "  - {name: f, dataset: " + folder.string() +
                                                           ", format: folder, camera: " + camera.string() + "}\n");
  refusedKeeping("cnnsvo-suite " + folder_suite.string() + " --out " + folder.string(),
                 "--out: " + folder.string() + ": expected a folder other than sequence f's images", folder / "000000.png");
  EXPECT_FALSE(fs::exists(folder / "suite.md"));
}

// A folder that takes no new files: read-only by its mode, or (as root, whom the mode does not
// stop) immutable. Empty when this file system has neither (the test then skips).
std::optional<fs::path> unwritableFolder(const fs::path& where) {
  const fs::path folder = where / "readonly";
  fs::create_directories(folder);
  fs::permissions(folder, fs::perms::owner_read | fs::perms::owner_exec);
  const auto takesFiles = [&] {
    const fs::path probe = folder / "probe";
    std::ofstream(probe).put('x');
    const bool made = fs::exists(probe);
    fs::remove(probe);
    return made;
  };
  if (takesFiles() && std::system(("chattr +i " + folder.string() + " 2>/dev/null").c_str()) != 0) return std::nullopt;
  if (takesFiles()) return std::nullopt;
  return folder;
}

void releaseFolder(const fs::path& folder) {
  (void)std::system(("chattr -i " + folder.string() + " 2>/dev/null").c_str());
  fs::permissions(folder, fs::perms::owner_all);
}

TEST_F(Apps, AnOutputFolderThatTakesNoFilesIsRefusedBeforeTheWork) {
  // cnnsvo-depth once ran the network and cnnsvo-convert read the whole model (seconds, 700 MB)
  // before finding that their output could not be written.
  const fs::path seq = synthDrive("--frames 1 --size 256x128");
  ASSERT_FALSE(HasFailure());
  const auto folder = unwritableFolder(dir_);
  if (!folder) GTEST_SKIP() << "this file system has neither a mode root obeys nor chattr +i";
  const auto refusedAtOnce = [&](const std::string& cmd, const std::string& message) {
    const auto r = runCommand((kBin / cmd).string(), dir_);
    EXPECT_EQ(r.exit_code, 2) << cmd << ": " << r.err;
    EXPECT_EQ(countLines(r.err), 1) << cmd << ": " << r.err;
    EXPECT_NE(r.err.find(message), std::string::npos) << cmd << ": " << r.err;
  };
  const std::string expected = ": expected a folder that takes new files (" + folder->string() + " does not)";
  refusedAtOnce("cnnsvo-depth " + (seq / "image_0" / "000000.png").string() + " --cpu --random-weights 1 --net-size 128x64 -o " +
                    (*folder / "d").string(),
                "--out: " + (*folder / "d").string() + expected);
  const fs::path graph = dir_ / "model.pb";
  std::ofstream(graph) << "not read: the output is checked first";
  refusedAtOnce("cnnsvo-convert " + graph.string() + " -o " + (*folder / "w.safetensors").string(),
                "--output: " + (*folder / "w.safetensors").string() + expected);
  refusedAtOnce("cnnsvo " + seq.string() + " --depth gt --sync --out " + folder->string(),
                "--out: " + folder->string() + expected);
  releaseFolder(*folder);
}

TEST_F(Apps, SvoWithoutANetworkRunsOnADatasetWithoutDepthMaps) {
  // --prior svo --init klt asks no depth prior: a folder of images without depth/ or depth_gt/
  // runs as it is (it once demanded depth maps for the default --depth files).
  const fs::path seq = synthDrive("--frames 30 --size 768x256");
  ASSERT_FALSE(HasFailure());
  fs::remove_all(seq / "depth_gt");
  const fs::path out = dir_ / "out";
  const auto r = runCommand((kBin / "cnnsvo").string() + " " + seq.string() + " --prior svo --init klt --sync --out " +
                                out.string(), dir_);
  ASSERT_EQ(r.exit_code, 0) << r.err;
  EXPECT_NE(r.out.find("depth prior: none (the SVO prior and the KLT first map use no depth)"), std::string::npos) << r.out;
  std::ifstream log_in(out / "log.json");
  const json log = json::parse(log_in);
  EXPECT_EQ(log.at("depth_prior"), "none");
  EXPECT_EQ(log.at("timings_ms").at("depth_prior_calls").get<int>(), 0);
  EXPECT_EQ(log.at("depth").at("failures").get<int>(), 0);
  EXPECT_GE(log.at("keyframes").get<int>(), 2) << "the KLT first map started";
  EXPECT_EQ(log.at("depth").at("maps_applied").get<int>(), 0);
  EXPECT_EQ(log.at("depth").at("keyframes_seeded"), log.at("keyframes"));
  // The default without --init klt still needs depth maps, and says where.
  const auto needs = runCommand((kBin / "cnnsvo").string() + " " + seq.string() + " --prior svo --sync --out " +
                                    (dir_ / "needs").string(), dir_);
  EXPECT_EQ(needs.exit_code, 2);
  EXPECT_NE(needs.err.find("depth maps (SEQ/depth/ or --depth-dir) for --depth files; without them --depth vulkan "
                           "or cpu with --weights, or --prior svo --init klt"),
            std::string::npos)
      << needs.err;
  EXPECT_EQ(countLines(needs.err), 1) << needs.err;
  // In a folder of images (a KITTI folder reads frame 0 when it opens), an unreadable first
  // image is an error naming it, before any output (it was a run of no frames whose plot
  // failed for want of poses), and the earlier run's outputs stay.
  const fs::path folder = dir_ / "images";
  fs::create_directories(folder);
  for (int i = 0; i < 5; ++i) {
    const std::string name = cv::format("%06d.png", i);
    fs::copy_file(seq / "image_0" / name, folder / name);
  }
  const fs::path camera = write("camera.yaml",
                                "cam_model: Pinhole\ncam_width: 768\ncam_height: 256\ncam_fx: 718.856\n"
                                "cam_fy: 718.856\ncam_cx: 384\ncam_cy: 128\n");
  const fs::path first = folder / "000000.png";
  { std::ofstream(first, std::ios::trunc); }
  const auto bad = runCommand((kBin / "cnnsvo").string() + " " + folder.string() + " --camera " + camera.string() +
                                  " --prior svo --init klt --sync --out " + out.string(), dir_);
  EXPECT_EQ(bad.exit_code, 2);
  EXPECT_EQ(countLines(bad.err), 1) << bad.err;
  EXPECT_NE(bad.err.find(first.string()), std::string::npos) << bad.err;
  std::ifstream log_again(out / "log.json");
  EXPECT_GE(json::parse(log_again).at("keyframes").get<int>(), 2) << "the earlier run's log";
}

TEST_F(Apps, EveryProgramPrintsItsBuildVersionAndTheJsonOutputsCarryIt) {
  // `PROGRAM --version`: one line "PROGRAM VERSION" on stdout, exit 0, the same version in every
  // program (one build) and in the JSON a benchmark prints, so that a figure names its build.
  std::string version;
  for (const std::string program : {"cnnsvo", "cnnsvo-eval", "cnnsvo-synth", "cnnsvo-depth", "cnnsvo-bench-depth",
                                    "cnnsvo-bench-tracking", "cnnsvo-bench-mapping", "cnnsvo-convergence",
                                    "cnnsvo-convert", "cnnsvo-suite"}) {
    const auto r = runCommand((kBin / program).string() + " --version", dir_);
    ASSERT_EQ(r.exit_code, 0) << program << ": " << r.err;
    ASSERT_EQ(countLines(r.out), 1) << r.out;
    ASSERT_EQ(r.out.rfind(program + " ", 0), 0u) << r.out;
    const std::string v = r.out.substr(program.size() + 1, r.out.size() - program.size() - 2);
    EXPECT_FALSE(v.empty()) << program;
    if (version.empty()) version = v;
    EXPECT_EQ(v, version) << program;
  }
  const auto bench = runCommand((kBin / "cnnsvo-bench-mapping").string() + " --runs 1 --points 50 --json", dir_);
  ASSERT_EQ(bench.exit_code, 0) << bench.err;
  EXPECT_EQ(json::parse(bench.out)["version"], version);
  const fs::path poses = write("poses.txt", "0 0 0 0 0 0 0 1\n1 1 0 0 0 0 0 1\n2 2 0 0 0 0 0 1\n3 3 1 0 0 0 0 1\n");
  const auto evaluated = runCommand((kBin / "cnnsvo-eval").string() + " " + poses.string() + " " +
                                        write("same.txt", readText(poses)).string() + " --json",
                                    dir_);
  ASSERT_EQ(evaluated.exit_code, 0) << evaluated.err;
  EXPECT_EQ(json::parse(evaluated.out)["version"], version);
  const fs::path seq = synthDrive("--frames 2 --size 64x32");
  ASSERT_FALSE(HasFailure());
  std::ifstream scene_in(seq / "scene.json");
  EXPECT_EQ(json::parse(scene_in)["version"], version) << "cnnsvo-synth's scene.json";
}

TEST_F(Apps, AnOutputFolderThatIsAFileFailsBeforeTheRun) {
  const fs::path file = write("results", "keep me\n");
  for (const std::string& cmd :
       {(kBin / "cnnsvo").string() + " --builtin-frames 5 --builtin-size 768x256 --cache-dir " +
            (dir_ / "cache").string() + " --sync --out " + file.string(),
        (kBin / "cnnsvo-suite").string() + " --out " + (file / "sub").string()}) {
    const auto r = runCommand(cmd, dir_);
    EXPECT_EQ(r.exit_code, 2) << cmd;
    EXPECT_NE(r.err.find("--out: " + file.string()), std::string::npos) << r.err;
    EXPECT_EQ(r.err.find("rendering"), std::string::npos) << "nothing ran: " << r.err;
    EXPECT_EQ(r.out.find("tracked"), std::string::npos) << r.out;
  }
  std::ifstream in(file);
  EXPECT_EQ(std::string((std::istreambuf_iterator<char>(in)), {}), "keep me\n");
}

TEST_F(Apps, ASuitesRelativeDatasetPathsAreReadFromItsFolder) {
  // dir_/drive and dir_/suites/s.yaml naming it "../drive" (and its ground truth and depth
  // maps likewise), run from dir_/elsewhere/deeper: the paths were read from the current folder only,
  // so the suite worked from one folder and not from another; `config` was already read so.
  const fs::path drive = synthDrive("--frames 12 --size 768x256");
  fs::create_directories(dir_ / "suites");
  fs::create_directories(dir_ / "elsewhere" / "deeper");  // where ../drive is not
  const auto suite = write("suites/s.yaml",
                           "runs: 1\npriors: [cnn]\nsync: true\nsequences:\n"
                           "  - {name: d, dataset: ../drive, ground_truth: ../drive/poses.txt, depth_dir: ../drive/depth_gt, "
                           "depth: files}\n");
  ASSERT_TRUE(fs::exists(drive / "poses.txt") && fs::is_directory(drive / "depth_gt"));
  const auto r = runCommand("cd " + (dir_ / "elsewhere" / "deeper").string() + " && " + (kBin / "cnnsvo-suite").string() + " " +
                                suite.string() + " --dry-run", dir_);
  EXPECT_EQ(r.exit_code, 0) << r.err;
  EXPECT_NE(r.out.find("d: dataset " + (dir_ / "suites" / "../drive").string()), std::string::npos) << r.out;
  // A camera file beside the suite, and weights: read from the suite's folder too (the garbage
  // weights are read, and refused by name, rather than missed).
  write("suites/cam.yaml", "cam_model: Pinhole\ncam_width: 768\ncam_height: 256\ncam_fx: 718.856\n"
                           "cam_fy: 718.856\ncam_cx: 384\ncam_cy: 128\n");
  write("suites/w.safetensors", "not a weights file");
  const auto camera_suite = write("suites/c.yaml", "runs: 1\npriors: [cnn]\nsync: true\nsequences:\n"
                                                   "  - {name: d, dataset: ../drive, camera: cam.yaml, depth: gt}\n");
  const auto with_camera = runCommand("cd " + (dir_ / "elsewhere" / "deeper").string() + " && " +
                                          (kBin / "cnnsvo-suite").string() + " " + camera_suite.string() + " --dry-run", dir_);
  EXPECT_EQ(with_camera.exit_code, 0) << with_camera.err;
  const auto weights_suite = write("suites/w.yaml", "depth: cpu\nweights: w.safetensors\nsequences:\n"
                                                    "  - {name: a, path: curves}\n");
  const auto with_weights = runCommand("cd " + (dir_ / "elsewhere" / "deeper").string() + " && " +
                                           (kBin / "cnnsvo-suite").string() + " " + weights_suite.string() + " --dry-run", dir_);
  EXPECT_EQ(with_weights.exit_code, 2);
  EXPECT_NE(with_weights.err.find((dir_ / "suites" / "w.safetensors").string()), std::string::npos) << with_weights.err;
  EXPECT_EQ(with_weights.err.find("a readable weights file"), std::string::npos) << with_weights.err;
  // And `config`, read so before: a parameter file beside the suite is read (its unknown key
  // refused by the file's suite-folder path).
  write("suites/p.yaml", "no_such_key: 1\n");
  const auto config_suite = write("suites/p_suite.yaml", "config: p.yaml\nruns: 1\nsequences:\n  - {name: a, path: curves}\n");
  const auto with_config = runCommand("cd " + (dir_ / "elsewhere" / "deeper").string() + " && " +
                                          (kBin / "cnnsvo-suite").string() + " " + config_suite.string() + " --dry-run", dir_);
  EXPECT_EQ(with_config.exit_code, 2);
  EXPECT_NE(with_config.err.find((dir_ / "suites" / "p.yaml").string() + ": no_such_key: expected a known parameter"),
            std::string::npos)
      << with_config.err;
  // A dataset without depth maps for `depth: files` says how to run without them.
  const auto no_maps = write("suites/n.yaml", "runs: 1\npriors: [cnn]\nsync: true\nsequences:\n"
                                              "  - {name: d, dataset: ../drive, depth: files}\n");
  const auto without = runCommand((kBin / "cnnsvo-suite").string() + " " + no_maps.string() + " --dry-run", dir_);
  EXPECT_EQ(without.exit_code, 2);
  EXPECT_EQ(countLines(without.err), 1) << without.err;
  EXPECT_NE(without.err.find("depth maps (SEQ/depth/ or depth_dir) for depth files; without them depth: vulkan or cpu "
                             "with weights, or priors: [svo] with init: klt"),
            std::string::npos)
      << without.err;
  // A name too long for the file system: named by the check that reads it (it was a raw
  // "filesystem error" while the suite was parsed).
  const auto long_suite = write("suites/l.yaml", "runs: 1\npriors: [cnn]\nsync: true\nsequences:\n"
                                                 "  - {name: d, dataset: ../drive, camera: " + std::string(300, 'a') +
                                                     "/cam.yaml, depth: gt}\n");
  const auto too_long = runCommand((kBin / "cnnsvo-suite").string() + " " + long_suite.string() + " --dry-run", dir_);
  EXPECT_EQ(too_long.exit_code, 2);
  EXPECT_EQ(countLines(too_long.err), 1) << too_long.err;
  EXPECT_NE(too_long.err.find("/cam.yaml: expected a readable camera YAML file"), std::string::npos) << too_long.err;
  // One that exists from the current folder is read from there, as before.
  const auto here = runCommand("cd " + (dir_ / "suites").string() + " && " + (kBin / "cnnsvo-suite").string() + " " +
                                   suite.string() + " --dry-run", dir_);
  EXPECT_EQ(here.exit_code, 0) << here.err;
  EXPECT_NE(here.out.find("d: dataset ../drive"), std::string::npos) << here.out;
}

TEST_F(Apps, SuiteReadsEveryFrameBeforeItsFirstRunAndKeepsTheEarlierTables) {
  // A dataset whose sixth image is truncated: the suite reads every frame before its first run,
  // a dry run's or not, so it stops there naming the image (exit 2) and runs nothing. It used
  // to find it during the sequence's run, after the earlier suite's tables had been replaced.
  const fs::path drive = synthDrive("--frames 12 --size 768x256");
  const fs::path png = drive / "image_0" / "000005.png";
  fs::resize_file(png, fs::file_size(png) / 2);
  const auto suite = write("suite.yaml",
                           "runs: 1\npriors: [cnn]\nsync: true\nsize: 768x256\nsequences:\n"
                           "  - {name: good, path: straight, frames: 12}\n"
                           "  - {name: broken, dataset: " + drive.string() + ", depth: gt}\n");
  const auto dry = runCommand((kBin / "cnnsvo-suite").string() + " " + suite.string() + " --dry-run --out " +
                                  (dir_ / "out").string(), dir_);
  EXPECT_EQ(dry.exit_code, 2) << dry.err;
  EXPECT_NE(dry.err.find("cnnsvo-suite: error: " + png.string()), std::string::npos) << dry.err;
  EXPECT_FALSE(fs::exists(dir_ / "out"));
  const fs::path out = dir_ / "out";
  fs::create_directories(out);
  write("out/suite.md", "an earlier suite");
  const auto r = runCommand((kBin / "cnnsvo-suite").string() + " " + suite.string() + " --cache-dir " +
                                (dir_ / "cache").string() + " --out " + out.string(),
                            dir_);
  EXPECT_EQ(r.exit_code, 2) << r.err;
  EXPECT_NE(r.err.find("cnnsvo-suite: error: " + png.string()), std::string::npos) << r.err;
  EXPECT_EQ(countLines(r.err), 1) << r.err;
  EXPECT_EQ(readText(out / "suite.md"), "an earlier suite");
  EXPECT_FALSE(fs::exists(out / "runs")) << "no run started";

  // A first ground-truth depth map without one finite positive depth seeds no first map: named
  // before any run too (the runs once ended with no pose and a plot error).
  const fs::path nan_drive = synthDrive("--frames 6 --size 768x256", "nan-drive");
  cv::Mat nan_depth = cnnsvo::io::readNpy((nan_drive / "depth_gt" / "depth_0.npy").string());
  nan_depth.setTo(std::numeric_limits<float>::quiet_NaN());
  cnnsvo::io::writeNpy((nan_drive / "depth_gt" / "depth_0.npy").string(), nan_depth);
  const auto nan_suite = write("nan.yaml", "runs: 1\npriors: [cnn]\nsync: true\nsize: 768x256\nsequences:\n"
                                           "  - {name: nan, dataset: " + nan_drive.string() + "}\n");
  const auto n = runCommand((kBin / "cnnsvo-suite").string() + " " + nan_suite.string() + " --dry-run", dir_);
  EXPECT_EQ(n.exit_code, 2) << n.err;
  EXPECT_NE(n.err.find("ground-truth depth of frame 0"), std::string::npos) << n.err;
  EXPECT_EQ(countLines(n.err), 1) << n.err;
  const auto main = runCommand((kBin / "cnnsvo").string() + " " + nan_drive.string() + " --sync --out " +
                                   (dir_ / "nan-out").string(), dir_);
  EXPECT_EQ(main.exit_code, 2) << main.err;
  EXPECT_NE(main.err.find(nan_drive.string() + ": ground-truth depth of frame 0 (SEQ/depth_gt/): expected at least "
                          "one finite positive depth"),
            std::string::npos)
      << main.err;
  EXPECT_FALSE(fs::exists(dir_ / "nan-out" / "log.json"));
}

TEST_F(Apps, SuiteStopsWhenItsOwnOutputsCannotBeWrittenAndKeepsTheEarlierTables) {
  // Files limited to 1 KiB (SIGXFSZ ignored: writes fail with EFBIG, as on a full disk): a run's
  // frames_kitti.txt (12 poses, about 1.7 KB; or keyframes_tum.txt first, with more than about
  // 10 keyframes) cannot be written. The suite used to count that
  // as the sequence's failure and go on, leaving the truncated file in runs/ and then
  // truncating suite.md over the earlier suite's tables. Now it stops at once (exit 2, the file
  // named), leaves no part of the run, runs nothing more and keeps the tables as they were.
  const fs::path drive = synthDrive("--frames 12 --size 768x256");
  ASSERT_FALSE(HasFailure());
  const auto suite = write("suite.yaml",
                           "runs: 1\npriors: [cnn]\nsync: true\nsize: 768x256\nsequences:\n"
                           "  - {name: first, dataset: " + drive.string() + ", depth: gt}\n"
                           "  - {name: second, dataset: " + drive.string() + ", depth: gt}\n");
  const fs::path out = dir_ / "out";
  fs::create_directories(out);
  write("out/suite.md", "an earlier suite");
  write("out/suite.json", "{}");
  const std::string command = (kBin / "cnnsvo-suite").string() + " " + suite.string() + " --out " + out.string();
  const auto full = runCommand("trap '' XFSZ; ulimit -f 1; " + command, dir_);
  EXPECT_EQ(full.exit_code, 2) << full.err;
  EXPECT_NE(full.err.find("error: " + (out / "runs" / "first-cnn-1").string() + "/"), std::string::npos) << full.err;
  EXPECT_NE(full.err.find(".txt: "), std::string::npos) << full.err;
  EXPECT_NE(full.err.find("(the suite stopped; the tables last written stay)"), std::string::npos) << full.err;
  EXPECT_EQ(full.err.find("second"), std::string::npos) << "nothing run after the failed write: " << full.err;
  EXPECT_FALSE(fs::exists(out / "runs" / "first-cnn-1"));
  EXPECT_EQ(readText(out / "suite.md"), "an earlier suite");
  EXPECT_EQ(readText(out / "suite.json"), "{}");
  // The tables themselves: a folder where suite.json's temporary file goes. The run's files are
  // written; the tables are not, and suite.md is not replaced without its suite.json.
  fs::create_directories(out / ".incoming-suite.json" / "x");
  const auto blocked = runCommand(command, dir_);
  EXPECT_EQ(blocked.exit_code, 2) << blocked.err;
  EXPECT_NE(blocked.err.find("error: " + (out / "suite.json").string() + ": "), std::string::npos) << blocked.err;
  EXPECT_TRUE(fs::exists(out / "runs" / "first-cnn-1" / "frames_kitti.txt"));
  EXPECT_EQ(readText(out / "suite.md"), "an earlier suite");
  EXPECT_FALSE(fs::exists(out / ".incoming-suite.md"));
}

TEST_F(Apps, SuiteInterruptedWritesTheTablesOfTheFinishedRuns) {
  // A paced suite of a 12-frame drive (about 1.2 s) and a 100-frame one (10 s), Ctrl-C once the
  // first run is reported: the second run is cut short and dropped, the first one's results
  // reach the tables, which say that the suite was interrupted; the status is 128 + SIGINT.
  const fs::path synth = kBin / "cnnsvo-synth";
  for (const auto& [name, frames] : {std::pair{"short", 12}, std::pair{"long", 100}}) {
    const auto made = runCommand(synth.string() + " --size 768x256 --frames " + std::to_string(frames) +
                                     " --out " + (dir_ / name).string(), dir_);
    ASSERT_EQ(made.exit_code, 0) << made.err;
  }
  const auto suite = write("suite.yaml",
                           "runs: 1\npriors: [cnn]\nsize: 768x256\nsequences:\n"
                           "  - {name: short, dataset: " + (dir_ / "short").string() + ", depth: gt}\n"
                           "  - {name: long, dataset: " + (dir_ / "long").string() + ", depth: gt}\n");
  const auto r = interruptOnceStderrShows((kBin / "cnnsvo-suite").string() + " " + suite.string() +
                                              " --playback-rate 1 --json --out " + (dir_ / "out").string(),
                                          "[1/2] short cnn run 1:");
  EXPECT_EQ(r.exit_code, 130) << r.err;
  const json j = json::parse(r.out);
  ASSERT_EQ(j["results"].size(), 1u) << r.out;
  EXPECT_EQ(j["results"][0]["sequence"], "short");
  const std::string why = j["interrupted"].get<std::string>();
  EXPECT_NE(why.find("SIGINT during long cnn run 1"), std::string::npos) << why;
  std::ifstream in(dir_ / "out" / "suite.md");
  const std::string md((std::istreambuf_iterator<char>(in)), {});
  EXPECT_NE(md.find("**Interrupted**"), std::string::npos) << md;
}

TEST_F(Apps, SuiteInterruptedWhileRenderingStopsAtOnceAndLeavesNoPartialDrive) {
  // Ctrl-C once a 300-frame drive's render is a tenth done: the render stopped between frames
  // (it once ran to the end, unacknowledged), nothing of the sequence ran, and the cache holds
  // no half-rendered folder.
  const fs::path cache = dir_ / "cache";
  const auto suite = write("render.yaml", "runs: 1\npriors: [svo]\nsize: 640x192\nsequences:\n"
                                          "  - {name: c, path: curves, frames: 300}\n");
  const auto r = interruptOnceStderrShows((kBin / "cnnsvo-suite").string() + " " + suite.string() + " --json --cache-dir " +
                                              cache.string() + " --out " + (dir_ / "out").string(),
                                          "rendering c (first use)");
  EXPECT_EQ(r.exit_code, 130) << r.err;
  EXPECT_NE(r.err.find("cnnsvo-suite: SIGINT: stopping"), std::string::npos) << r.err;
  const json j = json::parse(r.out);
  EXPECT_TRUE(j["results"].empty());
  EXPECT_NE(j["interrupted"].get<std::string>().find("interrupted by SIGINT while rendering c"), std::string::npos) << r.out;
  for (const auto& e : fs::directory_iterator(cache)) ADD_FAILURE() << "left in the cache: " << e.path();
}

TEST_F(Apps, SuiteCellsOfASequenceWithoutGroundTruthAreNotApplicableNotFailed) {
  const fs::path seq = synthDrive("--frames 12");
  ASSERT_FALSE(HasFailure());
  fs::remove(seq / "poses.txt");
  const auto suite = write("nogt.yaml", "runs: 1\npriors: [cnn]\nsync: true\nsequences:\n  - {name: nogt, dataset: " +
                                            seq.string() + "}\n");
  const auto r = runCommand((kBin / "cnnsvo-suite").string() + " " + suite.string() + " --out " +
                                (dir_ / "out").string(), dir_);
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const std::string md = readText(dir_ / "out" / "suite.md");
  EXPECT_NE(md.find("| nogt | n/a |"), std::string::npos) << md;
  EXPECT_EQ(md.find("| nogt | X |"), std::string::npos) << md;
}

TEST_F(Apps, SuiteDefaultPlanAndBadSuites) {
  // The built-in suite parses and names its drives (nothing is run).
  const auto plan = runCommand((kBin / "cnnsvo-suite").string() + " --dry-run", dir_);
  ASSERT_EQ(plan.exit_code, 0) << plan.err;
  EXPECT_NE(plan.out.find("kitti07-exposure"), std::string::npos) << plan.out;
  EXPECT_NE(plan.out.find("overexpose"), std::string::npos) << plan.out;
  EXPECT_NE(plan.out.find("50 runs"), std::string::npos) << plan.out;
  const auto paced = runCommand((kBin / "cnnsvo-suite").string() + " --dry-run --playback-rate 2", dir_);
  ASSERT_EQ(paced.exit_code, 0) << paced.err;
  EXPECT_NE((paced.out + paced.err).find("frames at 2 x their timestamps' pace"), std::string::npos) << paced.err;
  const auto bad_rate = runCommand((kBin / "cnnsvo-suite").string() + " --dry-run --playback-rate -2", dir_);
  EXPECT_EQ(bad_rate.exit_code, 2);
  EXPECT_NE(bad_rate.err.find("--playback-rate"), std::string::npos) << bad_rate.err;
  const auto overridden = runCommand((kBin / "cnnsvo-suite").string() + " " +
                                         write("overridden.yaml", "depth: cpu\nsequences:\n  - {name: a, path: curves, depth: simulated}\n").string() +
                                         " --dry-run", dir_);
  EXPECT_EQ(overridden.exit_code, 0) << "no sequence runs the network, so it needs no weights: " << overridden.err;
  // Bad suites: one line naming the file and the key.
  for (const auto& [text, key] : std::vector<std::pair<std::string, std::string>>{
           {"sequences: []\n", "sequences"},
           {"priors: [cnn, orb]\nsequences:\n  - {name: a, path: curves}\n", "priors"},
           {"sequences:\n  - {name: a, path: curves, dataset: /x}\n", "exactly one"},
           {"sequences:\n  - {name: a b, path: curves}\n", "name"},
           {"sequences:\n  - {name: a, path: zigzag}\n", "sequence a: path: zigzag"},
           {"size: 0x0\nsequences:\n  - {name: a, path: curves}\n", "size"},
           // The files a run would read are read by the dry run too.
           {"sequences:\n  - {name: a, trajectory: " +
                write("short.txt", std::string(3, ' ') + "1 0 0 0 0 1 0 0 0 0 1 0\n").string() + "}\n",
            "frame range"},
           {"sequences:\n  - {name: a, trajectory: " + write("nan.txt", "1 0 0 nan 0 1 0 0 0 0 1 0\n").string() +
                "}\n", "finite"},
           {"playback_rate: -1\nsequences:\n  - {name: a, path: curves}\n", "playback_rate"},
           // A misspelt key would run without what it asked for.
           {"run: 3\nsequences:\n  - {name: a, path: curves}\n", "run: expected one of the known keys"},
           {"sequences:\n  - {name: a, path: curves, frame: 20}\n", "frame: expected one of the known keys"},
           // A key the sequence's kind would ignore, a prior twice, no depth where one is needed.
           {"sequences:\n  - {name: a, dataset: /x, frames: 20}\n", "frames: expected a key of a rendered drive"},
           {"sequences:\n  - {name: a, path: curves, camera: c.yaml}\n", "camera: expected a key of a dataset"},
           {"sequences:\n  - {name: a, path: curves, first: 5}\n", "first: expected a key of a trajectory drive"},
           {"priors: [cnn, cnn]\nsequences:\n  - {name: a, path: curves}\n", "priors: expected each prior once"},
           {"sequences:\n  - {name: a, path: curves, frames: 20, faults: \"blank:15-25\"}\n", "within the sequence's 20 frames"},
           // Named as the suite's key of its sequence, not as cnnsvo-synth's --faults option.
           {"sequences:\n  - {name: a, path: curves, faults: bogus}\n", "sequence a: faults: bogus: expected KIND:RANGE"},
           {"depth: none\nsequences:\n  - {name: a, path: curves}\n", "priors [svo] and init klt"},
           {"priors: [svo]\nsequences:\n  - {name: a, path: curves, depth: none}\n", "priors [svo] and init klt"},
           // Values checked as the suite's keys, not as the command-line options they become.
           {"runs: 0\nsequences:\n  - {name: a, path: curves}\n", "bad.yaml: runs: 0: expected at least 1"},
           // A key twice (yaml-cpp read the first; the second, the last word, was lost).
           {"runs: 1\nruns: 2\nsequences:\n  - {name: a, path: curves}\n", "bad.yaml: runs: expected one value (the key appears twice)"},
           {"sequences:\n  - {name: a, path: curves, path: straight}\n", "path: expected one value (the key appears twice)"},
           {"init: bar\nsequences:\n  - {name: a, path: curves}\n", "bad.yaml: init: bar: expected"},
           {"params: foo\nsequences:\n  - {name: a, path: curves}\n", "bad.yaml: params: foo: expected"},
           {"sequences:\n  - {name: a, path: curves, depth: magic}\n", "sequence a: depth: magic: expected"},
           {"init: klt\nsequences:\n  - {name: a, path: curves}\n", "init: klt: expected priors [svo]"},
           {"sequences:\n  - {name: a, path: curves, depth: files}\n", "a rendered drive has ground-truth depth only"},
           // The network's keys: a size it takes, and only with the network, which needs weights.
           {"depth: cpu\nrandom_weights: 1\nnet_size: 500x256\nsequences:\n  - {name: a, path: curves}\n",
            "net_size: 500x256: expected positive multiples of 64"},
           {"net_size: 512x256\nsequences:\n  - {name: a, path: curves}\n", "net_size: expected depth vulkan or cpu"},
           {"random_weights: 3\nsequences:\n  - {name: a, path: curves}\n", "random_weights: expected depth vulkan or cpu"},
           {"depth: cpu\nsequences:\n  - {name: a, path: curves}\n", "weights / random_weights: expected exactly one"},
           {"depth: cpu\nweights: " + (dir_ / "missing.safetensors").string() + "\nsequences:\n  - {name: a, path: curves}\n",
            "a readable weights file"},
           // Read against the network before the first run, not by it.
           {"depth: cpu\nweights: " + write("garbage.safetensors", "not a weights file").string() +
                "\nsequences:\n  - {name: a, path: curves}\n",
            "garbage.safetensors"},
           // Whether the network runs is each sequence's own depth, else the suite's.
           {"depth: cpu\nrandom_weights: 1\nsequences:\n  - {name: a, path: curves, depth: simulated}\n",
            "random_weights: expected depth vulkan or cpu"}}) {
    const auto file = write("bad.yaml", text);
    const auto r = runCommand((kBin / "cnnsvo-suite").string() + " " + file.string() + " --dry-run", dir_);
    EXPECT_EQ(r.exit_code, 2) << text;
    EXPECT_NE(r.err.find(key), std::string::npos) << text << " -> " << r.err;
    EXPECT_EQ(std::count(r.err.begin(), r.err.end(), '\n'), 1) << r.err;
  }
}

TEST_F(Apps, SuiteSaysWhereTheCnnPriorCameFromAndFailsOnFailedPredictions) {
  // Three depth maps missing mid-drive: their keyframes took the SVO prior. The suite once
  // exited 0 and its tables said nothing, the CNN column partly measuring the SVO prior.
  const fs::path seq = synthDrive("--frames 30");
  ASSERT_FALSE(HasFailure());
  for (const char* name : {"depth_15.npy", "depth_20.npy", "depth_25.npy"}) ASSERT_TRUE(fs::remove(seq / "depth_gt" / name)) << name;
  const auto suite = write("depth.yaml", "runs: 1\npriors: [cnn]\nsync: true\nsequences:\n"
                                         "  - {name: holes, dataset: " + seq.string() + ", depth: gt}\n");
  const auto r = runCommand((kBin / "cnnsvo-suite").string() + " " + suite.string() + " --json --out " +
                                (dir_ / "out").string(), dir_);
  EXPECT_EQ(r.exit_code, 2) << r.err;
  EXPECT_NE(r.err.find("cnnsvo-suite: error: depth predictions failed in 1 run(s) (those keyframes took the SVO "
                       "prior), the first: holes cnn run 1: "), std::string::npos) << r.err;
  const json j = json::parse(r.out);
  ASSERT_EQ(j["results"].size(), 1u);
  const json& run = j["results"][0];
  const int seeded = run["keyframes_seeded"], with_depth = run["keyframes_with_depth_map"], failed = run["depth_failures"];
  EXPECT_GE(failed, 1);
  EXPECT_LE(failed, 3);
  EXPECT_EQ(run["depth_requests_skipped"], 0) << "synchronous: nothing is skipped";
  EXPECT_EQ(with_depth + failed, seeded);
  EXPECT_NE(r.err.find("depth map for " + std::to_string(with_depth) + " of " + std::to_string(seeded) + " keyframes, " +
                       std::to_string(failed) + " failed"), std::string::npos) << r.err;
  std::ifstream in(dir_ / "out" / "suite.md");
  const std::string md((std::istreambuf_iterator<char>(in)), {});
  EXPECT_NE(md.find("CNN prior runs: " + std::to_string(with_depth) + " of " + std::to_string(seeded) +
                    " keyframes seeded from a depth map (0 skipped while the depth worker was behind, " +
                    std::to_string(failed) + " failed predictions"), std::string::npos) << md;
}

TEST_F(Apps, SuiteChecksADatasetsDepthBeforeItRemovesAnEarlierSuitesOutputs) {
  // A dataset without the depth maps its prior reads failed only when the suite reached it, after
  // its earlier plots and run folders were removed; the dry run did not see it either.
  const fs::path seq = synthDrive("--frames 12 --size 480x144");
  ASSERT_FALSE(HasFailure());
  fs::remove_all(seq / "depth_gt");
  const fs::path out = dir_ / "out";
  fs::create_directories(out / "runs" / "a-svo-1");
  write("out/a.png", "an earlier suite's plot");
  const auto suite = write("s.yaml", "priors: [svo]\nsequences:\n  - {name: a, dataset: " + seq.string() + "}\n");
  for (const std::string dry : {" --dry-run", ""}) {
    const auto r = runCommand((kBin / "cnnsvo-suite").string() + " " + suite.string() + dry + " --out " + out.string(), dir_);
    EXPECT_EQ(r.exit_code, 2) << dry;
    EXPECT_NE(r.err.find("depth_gt: expected ground-truth depth maps (SEQ/depth_gt/) for depth simulated"),
              std::string::npos) << r.err;
    EXPECT_EQ(std::count(r.err.begin(), r.err.end(), '\n'), 1) << r.err;
  }
  EXPECT_TRUE(fs::exists(out / "a.png"));
  EXPECT_TRUE(fs::exists(out / "runs" / "a-svo-1"));
  // SVO with its KLT first map asks no depth: the plan says so, and the dataset runs as it is.
  const auto klt = write("klt.yaml", "priors: [svo]\ninit: klt\nsequences:\n  - {name: a, dataset: " + seq.string() + "}\n");
  const auto plan = runCommand((kBin / "cnnsvo-suite").string() + " " + klt.string() + " --dry-run --out " + out.string(), dir_);
  ASSERT_EQ(plan.exit_code, 0) << plan.err;
  EXPECT_NE(plan.out.find("a: dataset " + seq.string() + ", all its frames, depth none"), std::string::npos) << plan.out;
}

TEST_F(Apps, MainProgramGroundTruthAndFileDepthPriors) {
  // gt: the drive's exact depth as the prior (labelled as not a network); files: SEQ/depth/ is
  // required and its absence is a one-line error naming it.
  const std::string base = (kBin / "cnnsvo").string() + " --cache-dir " + (dir_ / "cache").string() +
                           " --builtin-frames 20 --sync";
  const auto gt = runCommand(base + " --depth gt --out " + (dir_ / "gt").string(), dir_);
  ASSERT_EQ(gt.exit_code, 0) << gt.err;
  EXPECT_NE(gt.out.find("ground-truth depth, not a network"), std::string::npos) << gt.out;
  std::ifstream in(dir_ / "gt" / "summary.json");
  const json summary = json::parse(in);
  EXPECT_EQ(summary["depth_prior"], "gt");
  // Exact depth: the map is at the true scale.
  EXPECT_NEAR(summary["scale"].get<double>(), 1.0, 0.03);
  const auto files = runCommand(base + " --depth files --out " + (dir_ / "files").string(), dir_);
  EXPECT_EQ(files.exit_code, 2);
  EXPECT_NE(files.err.find("SEQ/depth/"), std::string::npos) << files.err;
  EXPECT_EQ(std::count(files.err.begin(), files.err.end(), '\n'), 1) << "one line: " << files.err;
}

TEST_F(Apps, MainProgramFlipsForTheNetworkAndSaysWhenItReadsGreyImages) {
  // A dataset read grey (KITTI's image_0, the default) gives the network R = G = B, which it was
  // not trained on: the run warns. The built-in drive is rendered grey, so it is not warned of;
  // the same frames given as a dataset are. --flip adds monodepth's post-processing.
  const std::string builtin = (kBin / "cnnsvo").string() + " --cache-dir " + (dir_ / "cache").string() +
                              " --builtin-frames 6 --depth cpu --random-weights 1 --net-size 128x64 --sync --out ";
  const auto quiet = runCommand(builtin + (dir_ / "builtin").string(), dir_);
  ASSERT_EQ(quiet.exit_code, 0) << quiet.err;
  EXPECT_EQ(quiet.err.find("grey"), std::string::npos) << quiet.err;
  EXPECT_EQ(quiet.out.find("flip"), std::string::npos) << quiet.out;
  const fs::path drive = (*fs::directory_iterator(dir_ / "cache")).path();
  const auto r = runCommand((kBin / "cnnsvo").string() + " " + drive.string() +
                                " --depth cpu --random-weights 1 --net-size 128x64 --flip --sync --out " +
                                (dir_ / "flip").string(), dir_);
  ASSERT_EQ(r.exit_code, 0) << r.err;
  EXPECT_NE(r.err.find("cnnsvo: warning: the network reads the grey images (monodepth was trained on colour ones; "
                       "--color reads colour where the dataset has it)\n"), std::string::npos) << r.err;
  EXPECT_NE(r.out.find(", flip post-processing"), std::string::npos) << r.out;
}

TEST_F(Apps, MainProgramColourCamera) {
  // --color reads KITTI's image_2 with calibration P2. The built-in drive has only image_0: it is
  // refused naming image_2; with image_2 written (the grey frames as BGR) the run completes.
  const std::string render = (kBin / "cnnsvo").string() + " --cache-dir " + (dir_ / "cache").string() +
                             " --builtin-frames 12 --sync --out " + (dir_ / "grey").string();
  ASSERT_EQ(runCommand(render, dir_).exit_code, 0);
  const fs::path drive = (*fs::directory_iterator(dir_ / "cache")).path();
  const auto refused = runCommand((kBin / "cnnsvo").string() + " " + drive.string() + " --color --sync --out " +
                                      (dir_ / "colour").string(), dir_);
  EXPECT_EQ(refused.exit_code, 2);
  EXPECT_NE(refused.err.find("image_2"), std::string::npos) << refused.err;
  fs::create_directories(drive / "image_2");
  for (const auto& entry : fs::directory_iterator(drive / "image_0")) {
    const cv::Mat grey = cv::imread(entry.path().string(), cv::IMREAD_GRAYSCALE);
    cv::Mat bgr;
    cv::cvtColor(grey, bgr, cv::COLOR_GRAY2BGR);
    cv::imwrite((drive / "image_2" / entry.path().filename()).string(), bgr);
  }
  const auto r = runCommand((kBin / "cnnsvo").string() + " " + drive.string() + " --color --sync --out " +
                                (dir_ / "colour").string(), dir_);
  ASSERT_EQ(r.exit_code, 0) << r.err;
  std::ifstream log_in(dir_ / "colour" / "log.json");
  EXPECT_EQ(json::parse(log_in)["frames"].get<int>(), 12);
}
