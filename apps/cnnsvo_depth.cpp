// cnnsvo-depth: single-image metric depth with the monodepth ResNet50 (Vulkan, or the CPU twin
// with --cpu) through the same adaptor the mapper uses (NetworkDepthPredictor).
//
// Camera: --camera YAML gives the camera (the depth map has its size; a wider image is cropped
// on the right like a dataset frame). Without it the KITTI 00-02 camera is assumed
// (1241x376, fx = fy = 718.856, the network's training camera); for an image of another size
// that camera is scaled to the image (fx * W / 1241, fy * H / 376), i.e. the image is taken to
// be a resized KITTI frame, and the depth map has the image's size.
#include <CLI/CLI.hpp>
#include <chrono>
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <limits>
#include <filesystem>
#include <iostream>
#include <memory>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>
#include <optional>

#include "command_line.hpp"
#include "output_folder.hpp"
#include "cnnsvo/depth/cpu_network.hpp"
#include "cnnsvo/depth/network_depth_predictor.hpp"
#include "cnnsvo/depth/vulkan_network.hpp"
#include "cnnsvo/error.hpp"
#include "cnnsvo/io/camera_files.hpp"
#include "cnnsvo/io/depth_map_io.hpp"
#include "cnnsvo/io/image_loading.hpp"
#include "size_option.hpp"

using namespace cnnsvo;

namespace {
struct Options {
  std::string image, weights, camera, stem, net_size = "512x256", resize = "bilinear";
  std::optional<std::uint32_t> random_seed, device;
  bool cpu = false, flip = false;
};

// KITTI 00-02 left grey camera (calib.txt P0), scaled to an image of w x h.
geometry::PinholeCamera kittiCamera(int w, int h) {
  const double sx = w / 1241.0, sy = h / 376.0;
  return geometry::PinholeCamera(w, h, 718.856 * sx, 718.856 * sy, 607.1928 * sx, 185.2157 * sy);
}

depth::NetworkWeights networkWeights(const Options& o, const depth::NetworkGraph& graph) {
  if (!o.weights.empty()) return depth::loadNetworkWeights(o.weights, graph);
  return depth::randomWeights(graph, *o.random_seed);
}

// uint16 PNG, value = depth * 256 (KITTI's convention), 0 where there is no depth.
cv::Mat depth16(const cv::Mat& depth) {
  cv::Mat out(depth.size(), CV_16UC1);
  for (int y = 0; y < depth.rows; ++y)
    for (int x = 0; x < depth.cols; ++x) {
      const float d = depth.at<float>(y, x);
      out.at<std::uint16_t>(y, x) =
          std::isfinite(d) && d > 0 ? std::uint16_t(std::min(65535.0, std::round(d * 256.0))) : 0;
    }
  return out;
}

// The nearest positive finite depth: what the colour image's brightest colour stands for.
double nearestDepth(const cv::Mat& depth) {
  double nearest = std::numeric_limits<double>::infinity();
  for (int y = 0; y < depth.rows; ++y)
    for (int x = 0; x < depth.cols; ++x)
      if (const float d = depth.at<float>(y, x); std::isfinite(d) && d > 0) nearest = std::min(nearest, double(d));
  return nearest;
}

// The colour of inverse depth `u` of the image's largest (0 = no depth or infinitely far, 1 =
// the nearest depth): one definition for the image and its colour bar.
cv::Mat magma(const cv::Mat& u) {
  cv::Mat gray, color;
  u.convertTo(gray, CV_8UC1, 255.0);
  cv::applyColorMap(gray, color, cv::COLORMAP_MAGMA);
  return color;
}

// The colour bar under the image: inverse depth from 0 (left) to the nearest depth's (right),
// ticks at the depths 1, 2, 4 and 10 times the nearest one (u = 1, 1/2, 1/4, 1/10) and "inf"
// at u = 0, a label left out where it would run into the one to its right.
constexpr int kBarHeight = 12, kTickHeight = 3, kLabelHeight = 14;
constexpr double kLabelScale = 0.35;

cv::Mat colourBar(int width, double nearest) {
  cv::Mat u(1, width, CV_32FC1);
  for (int x = 0; x < width; ++x) u.at<float>(0, x) = width > 1 ? float(x) / float(width - 1) : 1.0f;
  cv::Mat bar(kBarHeight + kTickHeight + kLabelHeight, width, CV_8UC3, cv::Scalar(255, 255, 255));
  cv::repeat(magma(u), kBarHeight, 1, bar(cv::Rect(0, 0, width, kBarHeight)));
  int free_right = width + 4;  // labels are placed right to left, 4 px apart
  for (const double times : {1.0, 2.0, 4.0, 10.0, 0.0}) {
    if (times > 0 && !(nearest > 0)) continue;  // no depth anywhere: only "inf"
    const double at = times > 0 ? 1.0 / times : 0.0;
    const int x = int(std::lround(at * (width - 1)));
    char label[32];
    if (times > 0) std::snprintf(label, sizeof label, "%.3g m", nearest * times);
    else std::snprintf(label, sizeof label, "inf");
    int baseline = 0;
    const int w = cv::getTextSize(label, cv::FONT_HERSHEY_SIMPLEX, kLabelScale, 1, &baseline).width;
    const int left = std::clamp(x - w / 2, 0, std::max(0, width - w));
    if (left + w + 4 > free_right) continue;
    cv::line(bar, {x, kBarHeight}, {x, kBarHeight + kTickHeight - 1}, cv::Scalar(0, 0, 0));
    cv::putText(bar, label, {left, kBarHeight + kTickHeight + kLabelHeight - 3}, cv::FONT_HERSHEY_SIMPLEX,
                kLabelScale, cv::Scalar(0, 0, 0), 1, cv::LINE_AA);
    free_right = left;
  }
  return bar;
}

// Inverse depth (what the network sees best: near is bright) normalized by the nearest depth's
// (nearestDepth; infinite where there is no depth), with the colour bar that says which depth
// each colour is below it: the image's rows are the depth map's, pixel for pixel.
cv::Mat colorMap(const cv::Mat& depth, double nearest) {
  cv::Mat inv(depth.size(), CV_32FC1);  // (1 / d) / (1 / nearest)
  for (int y = 0; y < depth.rows; ++y)
    for (int x = 0; x < depth.cols; ++x) {
      const float d = depth.at<float>(y, x);
      inv.at<float>(y, x) = std::isfinite(d) && d > 0 ? float(nearest / d) : 0.0f;
    }
  cv::Mat image;
  cv::vconcat(magma(inv), colourBar(depth.cols, std::isfinite(nearest) ? nearest : 0.0), image);
  return image;
}

std::unique_ptr<depth::DisparityNetwork> makeNetwork(const Options& o,
                                                     std::unique_ptr<gpu::Context>& context) {
  const auto [w, h] = apps::parseSize(o.net_size, "--net-size");
  depth::NetworkGraph graph = depth::buildMonodepthResnet50(w, h);
  const depth::NetworkWeights weights = networkWeights(o, graph);
  const std::string source = o.weights.empty() ? "--random-weights" : o.weights;
  if (o.cpu) return std::make_unique<depth::CpuDisparityNetwork>(std::move(graph), weights, source);
  gpu::ContextOptions options;
  options.device_index = o.device;  // the context prints the chosen device
  context = std::make_unique<gpu::Context>(options);
  return std::make_unique<depth::VulkanDisparityNetwork>(*context, std::move(graph), weights,
                                                         source);
}

int run(const Options& o) {
  // The outputs' folder must exist and take files before the network runs (seconds on the
  // CPU), not after.
  const std::filesystem::path folder = std::filesystem::path(o.stem).parent_path();
  std::error_code ec;
  if (std::filesystem::path(o.stem).filename().empty() || std::filesystem::is_directory(o.stem, ec))
    throw InputError("--out", o.stem, "a file stem (STEM.npy, STEM_depth16.png, ...), not a folder");
  if (!folder.empty() && !std::filesystem::is_directory(folder, ec))
    throw InputError("--out", o.stem, "a stem in an existing folder (" + folder.string() + " is not one)");
  apps::requireWritableFolder(folder.empty() ? std::filesystem::path(".") : folder, "--out", o.stem);
  const std::string name = std::filesystem::path(o.stem).filename().string();
  const std::vector<std::string> outputs{name + ".npy", name + "_depth16.png", name + "_color.png", name + "_disp.npy"};
  apps::requireNoOutputIsAnInput(folder.empty() ? std::filesystem::path(".") : folder, outputs, "--out",
                                 {{"IMAGE", o.image}, {"--camera", o.camera}, {"--weights", o.weights}});
  cv::Mat image = io::readImage(o.image, true);
  const geometry::PinholeCamera camera =
      o.camera.empty() ? kittiCamera(image.cols, image.rows) : io::loadCameraYaml(o.camera);
  if (!o.camera.empty()) image = io::fitImageToCamera(image, camera, o.image);

  std::unique_ptr<gpu::Context> context;  // outlives the network (declared first)
  depth::NetworkPredictorOptions options;
  options.flip = o.flip;
  options.resize = o.resize == "area" ? kernels::ResizeFilter::Area : kernels::ResizeFilter::Bilinear;
  depth::NetworkDepthPredictor predictor(makeNetwork(o, context), options);
  std::cerr << "cnnsvo-depth: " << predictor.describe() << "\n";

  const auto t0 = std::chrono::steady_clock::now();
  const cv::Mat depth = predictor.predict(image, camera, {});
  const double ms =
      std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();

  // The four files as a set: a write that fails leaves an earlier run's set as it was.
  apps::OutputSet out(folder.empty() ? std::filesystem::path(".") : folder, outputs);
  out.write(name + ".npy", [&](const std::filesystem::path& p) { io::writeNpy(p.string(), depth); });
  out.write(name + "_depth16.png", [&](const std::filesystem::path& p) { io::writePng(p.string(), depth16(depth)); });
  const double nearest = nearestDepth(depth);  // the colour image's brightest colour
  out.write(name + "_color.png",
            [&](const std::filesystem::path& p) { io::writePng(p.string(), colorMap(depth, nearest)); });
  out.write(name + "_disp.npy",
            [&](const std::filesystem::path& p) { io::writeNpy(p.string(), predictor.lastDisparity()); });
  out.commit();
  std::cout << "cnnsvo-depth: " << o.image << " -> " << o.stem << ".npy " << depth.cols << "x"
            << depth.rows << " (camera fx " << camera.fx() << "), " << ms << " ms\n";
  // The colour image is scaled to this image's own nearest depth: say which that is.
  std::cout << "cnnsvo-depth: " << o.stem << "_color.png: inverse depth, brightest at the nearest "
            << nearest << " m, darker farther (1 / depth), a colour bar below"
            << (o.weights.empty() ? "; random weights: the depth means nothing" : "") << "\n";
  return 0;
}
}  // namespace

int main(int argc, char** argv) {
  CLI::App app{"Metric depth of one image with the monodepth ResNet50 (Vulkan or --cpu)"};
  Options o;
  app.add_option("IMAGE", o.image, "input image (up to 8192 pixels a side; grey or colour)")->required();
  auto* weights = app.add_option("--weights", o.weights, "safetensors weights (TF names, HWIO)");
  auto* random = app.add_option("--random-weights", o.random_seed,
                                "deterministic He-scaled random weights from SEED");
  weights->excludes(random);
  app.add_flag("--cpu", o.cpu, "run the CPU twin (kernels/) instead of Vulkan");
  app.add_option("--device", o.device, "Vulkan device index (default: the fastest kind present)");
  app.add_flag("--flip", o.flip, "monodepth post-processing: also run the mirrored image");
  app.add_option("--resize", o.resize, "resize of the image to the network input")
      ->check(CLI::IsMember({"bilinear", "area"}))
      ->capture_default_str();
  app.add_option("--camera", o.camera,
                 "camera YAML (rpg_svo keys); default: KITTI 00-02 (1241x376, fx 718.856) "
                 "scaled to the image size");
  app.add_option("-o,--out", o.stem,
                 "output stem: STEM.npy, STEM_depth16.png, STEM_color.png, "
                 "STEM_disp.npy")
      ->required();
  // For tests: a smaller network input (the weights do not depend on it).
  app.add_option("--net-size", o.net_size, "network input WIDTHxHEIGHT")->group("");
  if (const auto status = apps::parseCommandLine(app, argc, argv)) return *status;
  try {
    if (o.weights.empty() && !o.random_seed)
      throw InputError("command line", "--weights / --random-weights",
                       "one of --weights FILE or --random-weights SEED");
    // The CPU twin runs on no Vulkan device: the index would go unused (as cnnsvo refuses it).
    if (o.cpu && o.device) throw InputError("--device", std::to_string(*o.device) + " with --cpu", "a Vulkan run (drop --cpu)");
    return apps::stdoutStatus("cnnsvo-depth", run(o));
  } catch (const InputError& e) {
    std::cerr << "cnnsvo-depth: error: " << e.what() << std::endl;
    return 2;
  } catch (const gpu::NoDeviceError& e) {
    std::cerr << "cnnsvo-depth: error: " << e.what() << std::endl;
    return 2;
  } catch (const std::invalid_argument& e) {
    std::cerr << "cnnsvo-depth: error: " << e.what() << std::endl;
    return 2;
  } catch (const std::exception& e) {
    std::cerr << "cnnsvo-depth: error: " << apps::errorMessage(e) << std::endl;
    return 1;
  }
}
