#include "cnnsvo/io/depth_map_io.hpp"

#include <algorithm>
#include <bit>
#include <cctype>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <limits>
#include <sstream>
#include <vector>

#include <opencv2/imgcodecs.hpp>

#include "cnnsvo/error.hpp"
#include "cnnsvo/io/image_loading.hpp"

namespace cnnsvo::io {

// The .npy reader and writer move raw little-endian bytes.
static_assert(std::endian::native == std::endian::little, "npy I/O assumes a little-endian host");

namespace {
constexpr char kMagic[] = "\x93NUMPY";
constexpr size_t kMagicSize = 6;
constexpr float kNoDepth = std::numeric_limits<float>::quiet_NaN();

// Value of `key` in the npy header dict, from the first character after "'key':".
size_t findValue(const std::string& header, const std::string& key, const std::string& path) {
  const std::string quoted = "'" + key + "'";
  size_t pos = header.find(quoted);
  if (pos == std::string::npos) throw InputError(path, "npy header", "a '" + key + "' entry");
  pos = header.find(':', pos + quoted.size());
  if (pos == std::string::npos) throw InputError(path, "npy header", "':' after '" + key + "'");
  ++pos;
  while (pos < header.size() && std::isspace(static_cast<unsigned char>(header[pos]))) ++pos;
  return pos;
}

std::string parseDescr(const std::string& header, const std::string& path) {
  size_t pos = findValue(header, "descr", path);
  if (pos >= header.size() || (header[pos] != '\'' && header[pos] != '"'))
    throw InputError(path, "descr", "a quoted dtype string");
  const char quote = header[pos];
  const size_t end = header.find(quote, pos + 1);
  if (end == std::string::npos) throw InputError(path, "descr", "a quoted dtype string");
  return header.substr(pos + 1, end - pos - 1);
}

std::vector<long long> parseShape(const std::string& header, const std::string& path) {
  size_t pos = findValue(header, "shape", path);
  if (pos >= header.size() || header[pos] != '(')
    throw InputError(path, "shape", "a tuple (rows, cols)");
  const size_t end = header.find(')', pos);
  if (end == std::string::npos) throw InputError(path, "shape", "a tuple (rows, cols)");
  std::vector<long long> shape;
  std::string number;
  for (size_t i = pos + 1; i <= end; ++i) {
    const char c = header[i];
    if (std::isdigit(static_cast<unsigned char>(c))) {
      number += c;
    } else if (c == ',' || c == ')') {
      if (number.size() > 18)  // beyond any int, and beyond what std::stoll takes
        throw InputError(path, "shape", "dimensions of at most 18 digits, found " + number);
      if (!number.empty()) shape.push_back(std::stoll(number));
      number.clear();
    } else if (!std::isspace(static_cast<unsigned char>(c)) && c != 'L') {
      throw InputError(path, "shape", "a tuple of non-negative integers (rows, cols)");
    }
  }
  return shape;
}

// Depth maps wider than the camera are cropped on the right, like images.
cv::Mat fitDepthToCamera(const cv::Mat& depth, const geometry::PinholeCamera& camera,
                         const std::string& path) {
  const int w = camera.width(), h = camera.height();
  if (depth.cols == w && depth.rows == h) return depth;
  if (depth.cols > w && depth.rows == h) return depth(cv::Rect(0, 0, w, h)).clone();
  throw InputError(path, "depth size",
                   std::to_string(w) + "x" + std::to_string(h) +
                       " (camera size) or wider with the same height, found " +
                       std::to_string(depth.cols) + "x" + std::to_string(depth.rows));
}
constexpr float kMaxMedianDepthM = 1e5f;

// What a map of depths beyond kMaxMedianDepthM was expected to hold, with its median.
std::string farDepthsExpected(const cv::Mat& depth) {
  std::vector<float> valid;
  for (int r = 0; r < depth.rows; ++r)
    for (int c = 0; c < depth.cols; ++c)
      if (const float v = depth.at<float>(r, c); v > 0) valid.push_back(v);
  std::nth_element(valid.begin(), valid.begin() + long(valid.size() / 2), valid.end());
  std::ostringstream found;
  found << valid[valid.size() / 2];
  return "depths in metres for a depth prior (median at most 100 km, found " + found.str() + " m)";
}

// A depth prior must hold at least one usable depth (NaN marks the missing pixels).
cv::Mat requireUsableDepth(const cv::Mat& depth, DepthMapRole role, const std::string& path) {
  if (role != DepthMapRole::Prior) return depth;
  // NaN compares false, so this counts the finite positive pixels the loader kept.
  if (cv::countNonZero(depth > 0) == 0)
    throw InputError(path, "depth values",
                     "at least one finite positive depth in metres for a depth prior (all " +
                         std::to_string(depth.total()) + " pixels are missing: NaN, inf or <= 0)");
  // A median beyond 100 km is no camera's scene but a broken file (1e30 m ran to a map at a
  // scale of 1e-29, lost on most frames). The median (the n/2-th of the n valid depths) is
  // beyond it when at least n - n/2 are: counted per map, the median itself only to say so.
  const int valid = cv::countNonZero(depth > 0), beyond = cv::countNonZero(depth > kMaxMedianDepthM);
  if (beyond >= valid - valid / 2) throw InputError(path, "depth values", farDepthsExpected(depth));
  return depth;
}
}  // namespace

cv::Mat readNpy(const std::string& path) {
  refuseFolder(path, "", "a readable .npy file");
  std::ifstream in(path, std::ios::binary);
  if (!in) throw InputError(path, "", "a readable .npy file");
  const std::vector<char> bytes((std::istreambuf_iterator<char>(in)),
                                std::istreambuf_iterator<char>());
  if (bytes.size() < kMagicSize + 4 || std::memcmp(bytes.data(), kMagic, kMagicSize) != 0)
    throw InputError(path, "magic", "a .npy file starting with \\x93NUMPY");
  const auto major = static_cast<unsigned char>(bytes[6]);
  const auto minor = static_cast<unsigned char>(bytes[7]);
  size_t header_len = 0, header_start = 0;
  if (major == 1 && minor == 0) {
    header_len = static_cast<unsigned char>(bytes[8]) |
                 (static_cast<size_t>(static_cast<unsigned char>(bytes[9])) << 8);
    header_start = 10;
  } else if (major == 2 && minor == 0) {
    if (bytes.size() < 12) throw InputError(path, "npy header", "a complete header (file is truncated)");
    for (int k = 0; k < 4; ++k)
      header_len |= static_cast<size_t>(static_cast<unsigned char>(bytes[8 + k])) << (8 * k);
    header_start = 12;
  } else {
    throw InputError(path, "version",
                     "npy format version 1.0 or 2.0, found " + std::to_string(major) + "." +
                         std::to_string(minor));
  }
  if (header_start + header_len > bytes.size())
    throw InputError(path, "npy header", "a complete header (file is truncated)");
  const std::string header(bytes.data() + header_start, header_len);

  const std::string descr = parseDescr(header, path);
  size_t item_size = 0;
  if (descr == "<f4") item_size = 4;
  else if (descr == "<f8") item_size = 8;
  else
    throw InputError(path, "descr",
                     "'<f4' or '<f8' (little-endian float32/float64), found '" + descr + "'");

  const size_t fortran_pos = findValue(header, "fortran_order", path);
  if (header.compare(fortran_pos, 5, "False") != 0)
    throw InputError(path, "fortran_order", "False (C order)");

  const std::vector<long long> shape = parseShape(header, path);
  if (shape.size() != 2 || shape[0] <= 0 || shape[1] <= 0 ||
      shape[0] > std::numeric_limits<int>::max() || shape[1] > std::numeric_limits<int>::max()) {
    std::string found = "(";
    for (size_t k = 0; k < shape.size(); ++k) found += (k ? ", " : "") + std::to_string(shape[k]);
    throw InputError(path, "shape", "a 2-D non-empty shape (rows, cols), found " + found + ")");
  }
  const int rows = static_cast<int>(shape[0]), cols = static_cast<int>(shape[1]);

  const size_t data_start = header_start + header_len;
  const size_t found = bytes.size() - data_start;
  // rows * cols < 2^62 cannot wrap; times the item size it could, past any file's size.
  if (static_cast<size_t>(rows) * static_cast<size_t>(cols) > found)
    throw InputError(path, "data size", "a shape whose values fit in the file's " + std::to_string(found) +
                                            " data bytes, found (" + std::to_string(rows) + ", " +
                                            std::to_string(cols) + ") (file is truncated)");
  const size_t expected = static_cast<size_t>(rows) * static_cast<size_t>(cols) * item_size;
  if (found != expected)
    throw InputError(path, "data size",
                     std::to_string(expected) + " bytes for shape (" + std::to_string(rows) +
                         ", " + std::to_string(cols) + ") " + descr + ", found " +
                         std::to_string(found) + (found < expected ? " (file is truncated)" : ""));

  cv::Mat depth(rows, cols, CV_32FC1);
  const char* data = bytes.data() + data_start;
  for (int r = 0; r < rows; ++r) {
    float* out = depth.ptr<float>(r);
    for (int c = 0; c < cols; ++c) {
      const size_t k = static_cast<size_t>(r) * static_cast<size_t>(cols) + static_cast<size_t>(c);
      double v;
      if (item_size == 4) {
        float f;
        std::memcpy(&f, data + 4 * k, 4);
        v = f;
      } else {
        std::memcpy(&v, data + 8 * k, 8);
      }
      out[c] = (std::isfinite(v) && v > 0) ? static_cast<float>(v) : kNoDepth;
    }
  }
  return depth;
}

void writeNpy(const std::string& path, const cv::Mat& depth) {
  if (depth.type() != CV_32FC1 || depth.empty())
    throw InputError(path, "depth map", "a non-empty CV_32FC1 map to write");
  std::string header = "{'descr': '<f4', 'fortran_order': False, 'shape': (" +
                       std::to_string(depth.rows) + ", " + std::to_string(depth.cols) + "), }";
  // As numpy does: magic (6) + version (2) + length (2) + header, padded with spaces and ended
  // by '\n' to a multiple of 64 bytes.
  const size_t unpadded = kMagicSize + 4 + header.size() + 1;
  header.append((64 - unpadded % 64) % 64, ' ');
  header += '\n';
  std::ofstream out(path, std::ios::binary);
  if (!out) throw InputError(path, "", "a writable file");
  out.write(kMagic, kMagicSize);
  const char version[2] = {1, 0};
  out.write(version, 2);
  const auto len = static_cast<uint16_t>(header.size());
  const char len_bytes[2] = {static_cast<char>(len & 0xff), static_cast<char>(len >> 8)};
  out.write(len_bytes, 2);
  out.write(header.data(), static_cast<std::streamsize>(header.size()));
  for (int r = 0; r < depth.rows; ++r)
    out.write(reinterpret_cast<const char*>(depth.ptr<float>(r)),
              static_cast<std::streamsize>(depth.cols * sizeof(float)));
  out.close();  // the last buffer too: a full disk must not leave a short file that looks whole
  if (!out) throw InputError(path, "", "a writable file (write failed)");
}

namespace {
std::string npyName(const std::string& dir, int frame_number) {
  return (std::filesystem::path(dir) / ("depth_" + std::to_string(frame_number) + ".npy")).string();
}
std::string pngName(const std::string& dir, int frame_number) {
  char name[32];
  std::snprintf(name, sizeof(name), "%06d.png", frame_number);
  return (std::filesystem::path(dir) / name).string();
}
}  // namespace

std::string depthMapNames(const std::string& dir, int frame_number) {
  return npyName(dir, frame_number) + " (or " + pngName(dir, frame_number) + ")";
}

std::optional<cv::Mat> readDepthMap(const std::string& dir, int frame_number,
                                    const geometry::PinholeCamera& camera, DepthMapRole role) {
  namespace fs = std::filesystem;
  std::error_code ec;
  const std::string npy = npyName(dir, frame_number);
  if (fs::exists(npy, ec))
    return requireUsableDepth(fitDepthToCamera(readNpy(npy), camera, npy), role, npy);

  const std::string png = pngName(dir, frame_number);
  if (!fs::exists(png, ec)) return std::nullopt;
  const cv::Mat raw = decodeImageFile(png, cv::IMREAD_UNCHANGED, "depth png");
  if (raw.type() != CV_16UC1)
    throw InputError(png, "depth png", "a 16-bit single-channel PNG (value / 256 = metres)");
  cv::Mat depth(raw.rows, raw.cols, CV_32FC1);
  for (int r = 0; r < raw.rows; ++r) {
    const uint16_t* in = raw.ptr<uint16_t>(r);
    float* out = depth.ptr<float>(r);
    for (int c = 0; c < raw.cols; ++c) out[c] = in[c] == 0 ? kNoDepth : in[c] / 256.0f;
  }
  return requireUsableDepth(fitDepthToCamera(depth, camera, png), role, png);
}

}  // namespace cnnsvo::io
