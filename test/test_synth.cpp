// Synthetic drives: the rendered depth and poses are exact (a pixel moved with the ground truth
// lands on the same surface and the same texture in the next frame), renders are deterministic,
// exposure faults land where configured, texture gives FAST corners, the written KITTI folder
// reads back through the project's readers, and bad input is refused with InputError.
#include <gtest/gtest.h>
#include <fcntl.h>
#include <sys/file.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <nlohmann/json.hpp>
#include <opencv2/features2d.hpp>
#include <opencv2/imgcodecs.hpp>
#include <thread>

#include "cnnsvo/error.hpp"
#include "cnnsvo/io/dataset.hpp"
#include "cnnsvo/io/trajectory_io.hpp"
#include "cnnsvo/synth/builtin_drive.hpp"
#include "cnnsvo/synth/parametric_path.hpp"
#include "cnnsvo/synth/sequence_writer.hpp"
#include "cnnsvo/statistics.hpp"
#include "temp_dir.hpp"

namespace fs = std::filesystem;
using namespace cnnsvo;
using geometry::Vec2;
using geometry::Vec3;

namespace {

synth::DriveOptions smallDrive(int width, int height, int frames,
                               synth::PathKind kind = synth::PathKind::Curves) {
  synth::DriveOptions o;
  o.camera = synth::kittiLikeCamera(width, height);
  synth::PathOptions p;
  p.kind = kind;
  p.frames = frames;
  o.poses = synth::makeParametricPath(p);
  o.path_description = "test";
  return o;
}

bool identical(const cv::Mat& a, const cv::Mat& b) {
  return a.size() == b.size() && a.type() == b.type() && a.isContinuous() && b.isContinuous() &&
         std::memcmp(a.data, b.data, a.total() * a.elemSize()) == 0;
}

template <typename T>
double bilinear(const cv::Mat& m, double u, double v) {
  const int x = int(std::floor(u)), y = int(std::floor(v));
  const double fx = u - x, fy = v - y;
  return (1 - fy) * ((1 - fx) * m.at<T>(y, x) + fx * m.at<T>(y, x + 1)) +
         fy * ((1 - fx) * m.at<T>(y + 1, x) + fx * m.at<T>(y + 1, x + 1));
}

class TempDir {
 public:
  explicit TempDir(const std::string& name)
      : path_(cnnsvo::test::uniqueTempPath("synth_" + name)) {
    fs::remove_all(path_);
    fs::create_directories(path_);
  }
  ~TempDir() { fs::remove_all(path_); }
  const fs::path& path() const { return path_; }

 private:
  fs::path path_;
};

// Pixel correspondences frame k -> k+1 through the ground truth: textured pixels of k with
// finite depth whose moved point lands inside k+1 away from depth edges.
struct Correspondence {
  Vec2 px_k, px_next;
  double depth_moved;  // z of the moved point in frame k+1
};

std::vector<Correspondence> correspondences(const synth::DriveOptions& o,
                                            const synth::DriveFrame& a, const synth::DriveFrame& b,
                                            int k) {
  const auto& cam = o.camera;
  const geometry::SE3 T_next_k = o.poses[size_t(k + 1)].inverse() * o.poses[size_t(k)];
  std::vector<Correspondence> out;
  for (int y = 2; y < cam.height() - 2; ++y)
    for (int x = 2; x < cam.width() - 2; ++x) {
      const double d = a.depth.at<float>(y, x);
      if (!std::isfinite(d)) continue;
      const double gx = a.image.at<uchar>(y, x + 1) - a.image.at<uchar>(y, x - 1);
      const double gy = a.image.at<uchar>(y + 1, x) - a.image.at<uchar>(y - 1, x);
      if (std::hypot(gx, gy) < 20) continue;  // textured pixels only
      const Vec3 p =
          T_next_k * Vec3(d * (x - cam.cx()) / cam.fx(), d * (y - cam.cy()) / cam.fy(), d);
      if (p.z() <= 0.1) continue;
      const Vec2 q = cam.project(p);
      if (q.x() < 3 || q.y() < 3 || q.x() > cam.width() - 4 || q.y() > cam.height() - 4) continue;
      // Away from depth edges in both frames: all neighbours within 2 % of each other.
      bool edge = false;
      for (const cv::Mat* m : {&a.depth, &b.depth}) {
        const int cx = m == &a.depth ? x : int(std::lround(q.x())),
                  cy = m == &a.depth ? y : int(std::lround(q.y()));
        const double centre = m->at<float>(cy, cx);
        for (int dy = -2; dy <= 2 && !edge; ++dy)
          for (int dx = -2; dx <= 2 && !edge; ++dx) {
            const double n = m->at<float>(cy + dy, cx + dx);
            edge =
                !std::isfinite(n) || !std::isfinite(centre) || std::abs(n - centre) > 0.02 * centre;
          }
      }
      if (edge) continue;
      out.push_back({Vec2(x, y), q, p.z()});
    }
  return out;
}

TEST(SynthExactness, GroundTruthMovesPixelsOntoTheSameSurfaceAndTexture) {
  synth::DriveOptions o = smallDrive(620, 188, 32);
  o.formation.noise_sigma = 0;
  o.formation.vignetting = 0;  // brightness constancy holds exactly for the scene itself
  const synth::SyntheticDrive drive(o);
  const int k = 30;
  const synth::DriveFrame a = drive.render(k), b = drive.render(k + 1);
  const auto pairs = correspondences(o, a, b, k);
  ASSERT_GT(pairs.size(), 2000u);

  // Depth: the moved point's z agrees with frame k+1's depth map at the projection. Inverse depth
  // is affine in the pixel coordinates on a plane, so it is the quantity to interpolate.
  const cv::Mat inv_depth_next = 1.0 / b.depth;
  int agree = 0;
  std::vector<double> rel;
  for (const auto& c : pairs) {
    const double inv = bilinear<float>(inv_depth_next, c.px_next.x(), c.px_next.y());
    const double e = std::abs(1.0 / inv - c.depth_moved) / c.depth_moved;
    rel.push_back(e);
    agree += e < 0.01;
  }
  // The rest are occluded in k+1 (at k = 30, a strip at x ~ 562 whose point at 32 m is hidden
  // behind a surface at 12.6 m): about 240 pixels, 3 % of the pairs now that band-limited
  // textures leave fewer pixels with a strong gradient (7669, 13770 point-sampled).
  EXPECT_GT(double(agree) / double(pairs.size()), 0.96) << "of " << pairs.size();
  EXPECT_LT(median(rel), 1e-4);

  // Intensity: median |I_k(x) - I_k+1(x')| under 2 grey levels.
  const auto mad = [&](Vec2 shift) {
    std::vector<double> diff;
    for (const auto& c : pairs) {
      const Vec2 q = c.px_next + shift;
      diff.push_back(std::abs(a.image.at<uchar>(int(c.px_k.y()), int(c.px_k.x())) -
                              bilinear<uchar>(b.image, q.x(), q.y())));
    }
    return median(diff);
  };
  const double at_truth = mad(Vec2::Zero());
  // Textures are box-filtered over each pixel's footprint (synth/texture.hpp) and the optics blur
  // a little, so the image is band-limited and the same signal in both frames: only bilinear
  // interpolation and quantisation separate them (1.66; 4.76 with point-sampled textures).
  EXPECT_LT(at_truth, 2.0);

  // Patches of direct methods: 4x4 pixels around FAST corners of frame k, warped into k+1.
  std::vector<cv::KeyPoint> corners;
  cv::FAST(a.image, corners, 20, true);
  const geometry::SE3 T_next_k = o.poses[size_t(k + 1)].inverse() * o.poses[size_t(k)];
  double sq = 0;
  int patches = 0, pixels = 0;
  for (const cv::KeyPoint& kp : corners) {
    const int x0 = int(std::lround(kp.pt.x)), y0 = int(std::lround(kp.pt.y));
    if (x0 < 6 || y0 < 6 || x0 > o.camera.width() - 7 || y0 > o.camera.height() - 7) continue;
    std::vector<double> diff;
    const double centre = a.depth.at<float>(y0, x0);
    for (int y = y0 - 2; y < y0 + 2; ++y)
      for (int x = x0 - 2; x < x0 + 2; ++x) {
        const double d = a.depth.at<float>(y, x);
        if (!std::isfinite(d) || std::abs(d - centre) > 0.02 * centre) break;
        const Vec3 p = T_next_k * Vec3(d * (x - o.camera.cx()) / o.camera.fx(),
                                       d * (y - o.camera.cy()) / o.camera.fy(), d);
        const Vec2 q = o.camera.project(p);
        if (p.z() < 0.1 || q.x() < 1 || q.y() < 1 || q.x() > o.camera.width() - 2 ||
            q.y() > o.camera.height() - 2 ||
            std::abs(bilinear<float>(inv_depth_next, q.x(), q.y()) * p.z() - 1) > 0.01)
          break;  // occluded, or moved off the image
        diff.push_back(a.image.at<uchar>(y, x) - bilinear<uchar>(b.image, q.x(), q.y()));
      }
    if (diff.size() != 16) continue;
    ++patches;
    for (double e : diff) sq += e * e, ++pixels;
  }
  ASSERT_GT(patches, 100);
  const double patch_rms = std::sqrt(sq / pixels);
  std::cout << "exactness: median |dI| " << at_truth << " over " << pairs.size() << " pixels, rms "
            << patch_rms << " over " << patches << " 4x4 corner patches\n";
  EXPECT_LT(patch_rms, 5.0);  // 4.3 with the prefiltered textures; 10.4 point-sampled
  // Position: no global sub-pixel shift of the prediction within +-1 px (0.25 px steps) matches
  // the rendered content better than the prediction itself.
  for (double sx = -1; sx <= 1; sx += 0.25)
    for (double sy = -1; sy <= 1; sy += 0.25)
      if (sx != 0 || sy != 0) {
        EXPECT_GE(mad(Vec2(sx, sy)), at_truth) << "shift " << sx << "," << sy;
      }
}

TEST(SynthExactness, DepthIsTheZOfTheCentreRayOnTheRoad) {
  // Straight path, first frame (no pitch yet at t = 0): the road is the plane y = 1.65 of the
  // camera, so a road pixel in row v has depth 1.65 * fy / (v - cy).
  synth::DriveOptions o = smallDrive(320, 96, 1, synth::PathKind::Straight);
  const synth::SyntheticDrive drive(o);
  const cv::Mat depth = drive.render(0).depth;
  const int v = 95, u = 160;  // bottom row, centre of our lane
  EXPECT_NEAR(depth.at<float>(v, u), 1.65 * o.camera.fy() / (v - o.camera.cy()), 1e-3);
  EXPECT_TRUE(std::isinf(depth.at<float>(0, 160)));  // sky straight ahead, above the street
}

TEST(SynthDeterminism, SameSeedIsByteIdenticalAndAnotherSeedDiffers) {
  synth::DriveOptions o = smallDrive(320, 96, 6);
  o.formation.faults = synth::parseFaultSpec("gamma:2-3:0.7");
  const synth::SyntheticDrive first(o), second(o);
  for (int i : {0, 5}) {
    const auto a = first.render(i), b = second.render(i);
    EXPECT_TRUE(identical(a.image, b.image)) << "frame " << i;
    EXPECT_TRUE(identical(a.depth, b.depth)) << "frame " << i;
  }
  o.seed = 2;
  const synth::SyntheticDrive other(o);
  EXPECT_FALSE(identical(first.render(5).image, other.render(5).image));
  EXPECT_FALSE(identical(first.render(5).depth, other.render(5).depth));  // another layout
}

TEST(SynthFaults, LandOnTheConfiguredFramesWithTheConfiguredEffect) {
  synth::DriveOptions o = smallDrive(320, 96, 8);
  o.formation.faults = synth::parseFaultSpec(
      "blank:1-2:value=17,overexpose:3:gain=4,gamma:4-5:0.5,gain:6-6:gain=0.5");
  const synth::SyntheticDrive faulty(o);
  o.formation.faults.clear();
  const synth::SyntheticDrive clean(o);

  for (int i : {0, 7}) EXPECT_TRUE(identical(faulty.render(i).image, clean.render(i).image)) << i;
  for (int i : {1, 2}) {
    const cv::Mat img = faulty.render(i).image;
    double lo, hi;
    cv::minMaxLoc(img, &lo, &hi);
    EXPECT_EQ(lo, 17);
    EXPECT_EQ(hi, 17);
  }
  const cv::Mat over = faulty.render(3).image;
  EXPECT_GT(cv::countNonZero(over == 255) / double(over.total()), 0.3);
  EXPECT_LT(cv::countNonZero(clean.render(3).image == 255) / double(over.total()), 0.01);
  EXPECT_GT(cv::mean(faulty.render(4).image)[0],
            cv::mean(clean.render(4).image)[0] + 20);  // gamma < 1 brightens
  EXPECT_NEAR(cv::mean(faulty.render(6).image)[0], 0.5 * cv::mean(clean.render(6).image)[0], 1.0);
  EXPECT_TRUE(identical(faulty.render(3).depth, clean.render(3).depth));  // faults are image only
}

TEST(SynthImageFormation, NoiseAndVignettingHaveTheConfiguredStrength) {
  const auto cam = synth::kittiLikeCamera(620, 188);
  const cv::Mat flat(cam.height(), cam.width(), CV_32FC1, cv::Scalar(100.0f));
  synth::ImageFormationOptions o;
  o.vignetting = 0;
  o.noise_sigma = 4.0;
  cv::Scalar mean, stddev;
  cv::meanStdDev(synth::formImage(flat, cam, 3, 1, o), mean, stddev);
  EXPECT_NEAR(mean[0], 100.0, 0.1);
  EXPECT_NEAR(stddev[0], std::sqrt(16.0 + 1.0 / 12.0), 0.1);  // plus rounding to integers
  EXPECT_FALSE(
      identical(synth::formImage(flat, cam, 3, 1, o), synth::formImage(flat, cam, 4, 1, o)));
  o.noise_sigma = 0;
  o.vignetting = 0.5;
  const cv::Mat v = synth::formImage(flat, cam, 0, 1, o);
  const double dx = (0 - cam.cx()) / cam.fx(), dy = (0 - cam.cy()) / cam.fy();
  const double cos2 = 1 / (1 + dx * dx + dy * dy);
  EXPECT_NEAR(v.at<uchar>(0, 0), 100 * (1 - 0.5 * (1 - cos2 * cos2)), 0.5);  // cos^4 falloff
  EXPECT_EQ(v.at<uchar>(94, 310), 100);                                      // optical axis
}

TEST(SynthTexture, FastFindsHundredsOfCorners) {
  const auto corners = [](int w, int h) {
    synth::DriveOptions o = smallDrive(w, h, 1);
    std::vector<cv::KeyPoint> kp;
    cv::FAST(synth::SyntheticDrive(o).render(0).image, kp, 20, true);
    std::cout << "FAST corners at " << w << "x" << h << ": " << kp.size() << "\n";
    return kp.size();
  };
  // 771 and 434 at the time of writing. Point-sampled textures gave 1259 and 686, many of them
  // on the staircase of aliased edges and on sub-pixel noise, which no real camera shows.
  EXPECT_GT(corners(1241, 376), 600u);
  EXPECT_GT(corners(620, 188), 350u);
}

TEST(SynthReadBack, KittiReaderGetsTheRenderedImagesPosesAndDepth) {
  TempDir dir("readback");
  // 328 wide: the KITTI reader crops to a multiple of 16 (320), on the right.
  synth::DriveOptions o = smallDrive(328, 96, 3);
  o.seed = 7;
  const synth::SyntheticDrive drive(o);
  synth::writeKittiSequence(dir.path().string(), drive, nullptr);

  io::DatasetOptions options;
  options.format = io::DatasetFormat::Kitti;
  options.depth_dir = (dir.path() / "depth_gt").string();
  const auto dataset = io::openDataset(dir.path().string(), options);
  ASSERT_EQ(dataset->size(), 3u);
  EXPECT_EQ(dataset->camera().width(), 320);
  EXPECT_DOUBLE_EQ(dataset->camera().fx(), 718.856);
  EXPECT_DOUBLE_EQ(dataset->camera().cx(), 164.0);
  EXPECT_DOUBLE_EQ(dataset->camera().cy(), 48.0);
  const cv::Rect crop(0, 0, 320, 96);
  int sky = 0;
  for (size_t i = 0; i < 3; ++i) {
    const io::DatasetFrame f = dataset->frame(i);
    const synth::DriveFrame r = drive.render(int(i));
    EXPECT_TRUE(identical(f.image, r.image(crop).clone())) << i;
    ASSERT_TRUE(f.T_world_cam_gt.has_value());
    EXPECT_LT((f.T_world_cam_gt->matrix() - o.poses[i].matrix()).cwiseAbs().maxCoeff(), 1e-6);
    EXPECT_NEAR(f.timestamp, 0.1 * double(i), 1e-9);
    ASSERT_EQ(f.depth.size(), crop.size());
    for (int y = 0; y < 96; ++y)
      for (int x = 0; x < 320; ++x) {
        const float want = r.depth.at<float>(y, x), got = f.depth.at<float>(y, x);
        if (std::isfinite(want)) {
          ASSERT_EQ(got, want) << x << "," << y;
        } else {
          ASSERT_TRUE(std::isnan(got)) << x << "," << y;  // sky: +inf on disk, NaN = none when read
          ++sky;
        }
      }
  }
  EXPECT_GT(sky, 0);
  std::ifstream in(dir.path() / "scene.json");
  const nlohmann::json scene = nlohmann::json::parse(in);
  EXPECT_EQ(scene["seed"], 7);
  EXPECT_EQ(scene["size"], "328x96");
  EXPECT_GT(scene["objects"]["facades"].get<int>(), 0);
  EXPECT_GT(scene["objects"]["parked_cars"].get<int>(), 0);
}

TEST(SynthTrajectory, KittiSliceStartsAtTheWorldOriginAndKeepsRelativePoses) {
  TempDir dir("slice");
  io::Trajectory t;
  for (int i = 0; i < 5; ++i)
    t.poses.emplace_back(geometry::SO3::exp(Vec3(0, 0.05 * i, 0)),
                         Vec3(0.3 * i, 0.01 * i, 2.0 * i));
  const std::string path = (dir.path() / "poses.txt").string();
  io::writeTrajectory(path, t, io::TrajectoryFormat::Kitti);
  const auto slice = synth::trajectorySlice(path, 2, 3);
  ASSERT_EQ(slice.size(), 3u);
  EXPECT_LT((slice[0].matrix() - geometry::Mat4::Identity()).cwiseAbs().maxCoeff(), 1e-9);
  const geometry::SE3 want = t.poses[2].inverse() * t.poses[4];
  EXPECT_LT((slice[2].matrix() - want.matrix()).cwiseAbs().maxCoeff(), 1e-6);
  EXPECT_THROW(synth::trajectorySlice(path, 3, 3), InputError);
  EXPECT_THROW(synth::trajectorySlice(path, -1, 2), InputError);
  EXPECT_THROW(synth::trajectorySlice(path, 0, 0), InputError);
  EXPECT_THROW(synth::trajectorySlice((dir.path() / "missing.txt").string(), 0, 1), InputError);
}

TEST(SynthTrajectory, CameraLooksWhereTheCarDrivesAndStopAndGoIsContinuous) {
  // Curves: the optical axis (R e_z, flattened to the ground) points along the motion; a
  // heading sign error would look up to the bends' 45 degrees away from the road ahead.
  synth::PathOptions curves;
  curves.frames = 140;  // one full 14 s cycle of left and right bends at 10 Hz
  const auto poses = synth::makeParametricPath(curves);
  double max_heading = 0, max_angle_deg = 0;
  for (size_t i = 0; i + 1 < poses.size(); ++i) {
    Vec3 axis = poses[i].rotation() * Vec3::UnitZ();
    Vec3 motion = poses[i + 1].translation() - poses[i].translation();
    axis.y() = motion.y() = 0;
    max_angle_deg = std::max(max_angle_deg, std::acos(std::clamp(
        axis.normalized().dot(motion.normalized()), -1.0, 1.0)) * 180.0 / M_PI);
    max_heading = std::max(max_heading, std::abs(std::atan2(axis.x(), axis.z())));
  }
  EXPECT_GT(max_heading * 180.0 / M_PI, 30.0);  // the bends turn the camera
  EXPECT_LT(max_angle_deg, 0.5);  // the motion lags the heading by half a frame at most
  // Stop-and-go, one 12 s cycle at 10 m/s: 5 s cruise, 2 s braking (10 m), 1 s standing, 2 s
  // accelerating (10 m), 2 s cruise: 90 m, with no jump in speed between frames.
  synth::PathOptions stop;
  stop.kind = synth::PathKind::StopAndGo;
  stop.frames = 121;
  const auto sg = synth::makeParametricPath(stop);
  double length = 0, max_change = 0, previous = -1;
  for (size_t i = 0; i + 1 < sg.size(); ++i) {
    const double step = (sg[i + 1].translation() - sg[i].translation()).norm();
    length += step;
    if (previous >= 0) max_change = std::max(max_change, std::abs(step - previous));
    previous = step;
  }
  EXPECT_NEAR(length, 90.0, 0.1);
  EXPECT_LT(max_change, 0.06);  // 0.5 m/s per frame while braking: 0.05 m per step
}

TEST(SynthTrajectory, StreetAlongKittiSequenceKeepsTheCameraOnTheRoad) {
  const fs::path gt = fs::path(CNNSVO_DATA_DIR) / "kitti_gt" / "00.txt";
  if (!fs::exists(gt)) GTEST_SKIP() << gt << " not present";
  synth::DriveOptions o;
  o.camera = synth::kittiLikeCamera(320, 96);
  o.poses = synth::trajectorySlice(gt.string(), 0, 400);  // includes the first right turn
  const synth::SyntheticDrive drive(o);
  EXPECT_GT(drive.scene().counts.facades, 10);
  for (int i = 0; i < 400; i += 40) {
    const cv::Mat depth = drive.render(i).depth;
    // Nothing closer than 1.5 m ahead at eye level: the camera is not inside an object.
    for (int x = 0; x < 320; ++x)
      EXPECT_GT(depth.at<float>(48, x), 1.5f) << "frame " << i << " x " << x;
  }
}

TEST(SynthBadInput, MalformedFaultSpecsAndSizesThrowInputError) {
  for (const char* spec : {"blank", "blank:10-5", "foo:1-2", "gain:1-2", "gamma:1-2:x",
                           "gamma:1-2:-1", "overexpose:1-2:gamma=3", "blank:1-2:300", "blank:-1-2",
                           "blank:a-b", ",", "blank:1-2,", "blank:1-2:3:4", "gamma:1-2:nan"})
    EXPECT_THROW(synth::parseFaultSpec(spec), InputError) << spec;
  const auto ok = synth::parseFaultSpec(
      "blank:100-110,overexpose:150-170:gain=4,gamma:60-70:0.5,blank:5:value=9");
  ASSERT_EQ(ok.size(), 4u);
  EXPECT_EQ(ok[0].kind, synth::FaultKind::Blank);
  EXPECT_EQ(ok[0].first, 100);
  EXPECT_EQ(ok[0].last, 110);
  EXPECT_EQ(ok[1].value, 4);
  EXPECT_EQ(ok[2].value, 0.5);
  EXPECT_EQ(ok[3].first, 5);
  EXPECT_EQ(ok[3].last, 5);
  EXPECT_EQ(ok[3].value, 9);
  // A fault that starts beyond the drive covers nothing: a spec meant for another drive.
  synth::DriveOptions drive;
  synth::PathOptions path;
  path.frames = 5;
  drive.poses = synth::makeParametricPath(path);
  drive.formation.faults = synth::parseFaultSpec("blank:100-110");
  EXPECT_THROW(synth::SyntheticDrive{drive}, InputError);
  // One that runs past the end was recorded in scene.json as it was not applied.
  drive.formation.faults = synth::parseFaultSpec("blank:3-20");
  EXPECT_THROW(synth::SyntheticDrive{drive}, InputError);
  drive.formation.faults = synth::parseFaultSpec("blank:3-4");
  EXPECT_NO_THROW(synth::SyntheticDrive{drive});
  path.speed_mps = std::nan("");
  EXPECT_THROW(synth::makeParametricPath(path), InputError);
  path.speed_mps = -1;
  EXPECT_THROW(synth::makeParametricPath(path), InputError);
  for (const char* size : {"0x10", "abc", "10x", "x10", "10x0", "-5x5", "10x10x1", "99999x10"})
    EXPECT_THROW(synth::parseImageSize(size), InputError) << size;
  EXPECT_EQ(synth::parseImageSize("1241x376"), cv::Size(1241, 376));
  // Up to the largest image the programs read back: a drive rendered at 8193 px was refused
  // only when read.
  EXPECT_EQ(synth::parseImageSize("8192x16"), cv::Size(8192, 16));
  for (const char* size : {"8193x16", "16x8193", "16384x16"})
    EXPECT_THROW(synth::parseImageSize(size), InputError) << size;
}

TEST(SynthProgram, BadSizeIsAOneLineErrorWithExitCode2) {
  TempDir dir("program");
  const std::string err = (dir.path() / "err.txt").string();
  const std::string cmd = std::string(CNNSVO_BIN_DIR) + "/cnnsvo-synth --out " +
                          (dir.path() / "seq").string() + " --size 0x10 2>" + err;
  const int status = std::system(cmd.c_str());
  ASSERT_TRUE(WIFEXITED(status));
  EXPECT_EQ(WEXITSTATUS(status), 2);
  std::ifstream in(err);
  const std::string text((std::istreambuf_iterator<char>(in)), {});
  EXPECT_EQ(std::count(text.begin(), text.end(), '\n'), 1) << text;
  EXPECT_NE(text.find("--size"), std::string::npos) << text;
  EXPECT_FALSE(fs::exists(dir.path() / "seq"));
}

}  // namespace

// ---- the built-in drive cache ----

TEST(BuiltinDrive, RenderedOnceAtomicallyAndReused) {
  const fs::path root = cnnsvo::test::uniqueTempPath("builtin_cache_test");
  fs::remove_all(root);
  synth::BuiltinDriveSpec spec;
  spec.width = 160;
  spec.height = 48;
  spec.frames = 6;
  // Temporary folders: a render in progress (its lock held, here by this test) must not matter
  // and stays; an abandoned one (killed mid-render: hundreds of MB under a name nobody reuses,
  // its lock released with the process) is removed; what no render made stays.
  const fs::path running = root / (".tmp-" + synth::builtinDriveName(spec) + "-1-0");
  fs::create_directories(running);
  const int held = ::open((running / ".rendering").c_str(), O_CREAT | O_RDWR, 0644);
  ASSERT_GE(held, 0);
  ASSERT_EQ(::flock(held, LOCK_EX), 0);
  const fs::path abandoned = root / (".tmp-" + synth::builtinDriveName(spec) + "-999-3");
  fs::create_directories(abandoned / "image_0");
  std::ofstream(abandoned / ".rendering").put('\n');
  const fs::path not_a_render = root / ".tmp-my-backup-4000000-old";
  fs::create_directories(not_a_render);
  std::ofstream(not_a_render / ".rendering").put('\n');
  fs::create_directories(root / ".tmp-builtin-drive-v2-x-99999999999999999999-0");  // no lock: kept
  std::string a, b;
  std::thread t1([&] { a = synth::ensureBuiltinDrive(spec, root.string()); });
  std::thread t2([&] { b = synth::ensureBuiltinDrive(spec, root.string()); });
  t1.join();
  t2.join();
  EXPECT_EQ(a, b);
  EXPECT_EQ(fs::path(a).filename().string(), synth::builtinDriveName(spec));
  EXPECT_NE(synth::builtinDriveName(spec).find("v" + std::to_string(synth::kBuiltinDriveVersion)),
            std::string::npos);
  io::DatasetOptions options;
  const auto ds = io::openDataset(a, options);
  ASSERT_EQ(ds->size(), 6u);
  EXPECT_FALSE(ds->frame(5).depth_gt.empty());
  EXPECT_TRUE(ds->groundTruth().has_value());
  // Only the finished drive and the three others remain: no half-written copies.
  EXPECT_FALSE(fs::exists(abandoned));
  EXPECT_TRUE(fs::exists(running));
  EXPECT_TRUE(fs::exists(not_a_render));
  EXPECT_FALSE(fs::exists(fs::path(a) / ".rendering"));
  int entries = 0;
  for (const auto& e : fs::directory_iterator(root)) {
    (void)e;
    ++entries;
  }
  EXPECT_EQ(entries, 4);
  const auto stamp = fs::last_write_time(fs::path(a) / "poses.txt");
  EXPECT_EQ(synth::ensureBuiltinDrive(spec, root.string()), a);
  EXPECT_EQ(fs::last_write_time(fs::path(a) / "poses.txt"), stamp);
  // A render its progress callback stops (Ctrl-C in cnnsvo-suite) leaves no folder behind.
  spec.frames = 8;
  struct Stop {};
  EXPECT_THROW(synth::ensureBuiltinDrive(spec, root.string(), [](size_t done, size_t) { if (done >= 2) throw Stop{}; }),
               Stop);
  EXPECT_FALSE(fs::exists(root / synth::builtinDriveName(spec)));
  entries = 0;
  for (const auto& e : fs::directory_iterator(root)) entries += e.path().filename().string().rfind(".tmp-", 0) == 0;
  EXPECT_EQ(entries, 3) << "the render in progress's, the backup and the lockless one";
  ::close(held);
  fs::remove_all(root);
}
