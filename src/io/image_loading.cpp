#include "cnnsvo/io/image_loading.hpp"

#include <algorithm>
#include <cctype>
#include <cerrno>
#include <cstdint>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <mutex>
#include <sstream>
#include <vector>

#include <opencv2/imgcodecs.hpp>
#include <sys/mman.h>
#include <unistd.h>
#include <zlib.h>

#include "cnnsvo/error.hpp"
#include "cnnsvo/io/image_header.hpp"

namespace cnnsvo::io {

namespace {
std::string sizeText(int width, int height) {
  return std::to_string(width) + "x" + std::to_string(height);
}

// The whole file in one read (images are read once per frame).
std::vector<unsigned char> fileBytes(const std::string& path, const std::string& field) {
  std::ifstream in(path, std::ios::binary | std::ios::ate);
  if (!in) throw InputError(path, field, "a readable image file");
  std::vector<unsigned char> bytes(size_t(in.tellg()));
  in.seekg(0);
  if (!in.read(reinterpret_cast<char*>(bytes.data()), std::streamsize(bytes.size())))
    throw InputError(path, field, "a readable image file");
  return bytes;
}

// A PNG is the 8-byte signature and chunks (4-byte big-endian length, 4-byte type, data, CRC)
// up to IEND. Walking them, and checking each chunk's CRC, finds a truncated or damaged file
// before libpng does: libpng prints its own "libpng error: ..." line on stderr first, which
// would make the one-line error two.
std::uint32_t bigEndian32(const unsigned char* p) {
  return (std::uint32_t(p[0]) << 24) | (std::uint32_t(p[1]) << 16) | (std::uint32_t(p[2]) << 8) | p[3];
}
// CRC-32 (ISO 3309, the PNG specification's Annex D; zlib's crc32), over a chunk's type and data.
std::uint32_t pngCrc(const unsigned char* data, size_t size) {
  return std::uint32_t(crc32(crc32(0L, Z_NULL, 0), data, static_cast<uInt>(size)));
}
void checkPngChunks(const std::vector<unsigned char>& b, const std::string& path, const std::string& field) {
  size_t at = 8;
  while (at + 12 <= b.size()) {
    const size_t length = bigEndian32(&b[at]);
    const std::string type(b.begin() + long(at + 4), b.begin() + long(at + 8));
    if (length > b.size() - at - 12) break;
    if (pngCrc(&b[at + 4], 4 + length) != bigEndian32(&b[at + 8 + length])) {
      const bool named = std::all_of(type.begin(), type.end(), [](char c) { return std::isalpha(static_cast<unsigned char>(c)); });
      throw InputError(path, field, "an undamaged PNG (the CRC of its " + (named ? type + " " : std::string()) +
                                        "chunk at byte " + std::to_string(at) + " does not match)");
    }
    if (type == "IEND") return;
    at += 12 + length;
  }
  throw InputError(path, field,
                   "a complete PNG (the file ends at byte " + std::to_string(b.size()) + " before its IEND chunk)");
}

// What the image decoders print on stderr while `decode` runs: libpng ("libpng error: IDAT:
// incorrect data check", a damaged zlib stream under a valid CRC) and libjpeg ("Corrupt JPEG
// data: premature end of data segment") write their own lines, which would make a one-line error
// two. Their lines that say the data is damaged are returned for the caller's message; libpng's
// warnings (an sRGB profile it does not like) are dropped; every other line (libjpeg's
// "extraneous bytes" on an image it decoded whole, another thread's line printed in these
// microseconds) is written back to stderr afterwards, so nothing is lost. One capture at a time
// in the process: two at once would save and restore each other's redirection.
class DecoderMessages {
 public:
  DecoderMessages() : lock_(mutex()) {
    std::fflush(stderr);
    const int sink = sinkFd();
    if (sink < 0 || ftruncate(sink, 0) != 0 || lseek(sink, 0, SEEK_SET) != 0) return;  // no capture
    saved_ = dup(STDERR_FILENO);
    if (saved_ >= 0 && dup2(sink, STDERR_FILENO) < 0) {
      close(saved_);
      saved_ = -1;
    }
  }
  DecoderMessages(const DecoderMessages&) = delete;
  DecoderMessages& operator=(const DecoderMessages&) = delete;
  ~DecoderMessages() {
    if (!reported_) errors();  // an exception left before: the programs' lines still go out
  }

  // Ends the capture; the decoders' error lines, joined by "; " (empty: none).
  std::string errors() {
    restore();
    reported_ = true;
    std::string errors;
    for (const std::string& line : lines_) {
      if (line.rfind("libpng warning", 0) == 0) continue;
      if (saysDamaged(line)) {
        if (errors.size() < kMaxErrorText) errors += (errors.empty() ? "" : "; ") + printable(line);
      } else {
        std::fprintf(stderr, "%s\n", line.c_str());
      }
    }
    return errors;
  }

 private:
  // libpng's errors, and libjpeg's words for data that ends early or does not decode (its
  // jerror.h: "Premature end of JPEG file", "Corrupt JPEG data: premature end of data segment",
  // "Corrupt JPEG data: bad Huffman code", ...); not its "extraneous bytes before marker".
  static bool saysDamaged(const std::string& line) {
    if (line.rfind("libpng error", 0) == 0 || line.rfind("Premature end of JPEG file", 0) == 0) return true;
    return line.rfind("Corrupt JPEG data: ", 0) == 0 && line.find("extraneous bytes") == std::string::npos;
  }
  static constexpr size_t kMaxErrorText = 300;
  // A message for one line: control and non-ASCII bytes as '?'.
  static std::string printable(std::string text) {
    for (char& c : text)
      if (static_cast<unsigned char>(c) < 32 || static_cast<unsigned char>(c) > 126) c = '?';
    return text;
  }
  void restore() {
    if (saved_ < 0) return;
    std::fflush(stderr);
    dup2(saved_, STDERR_FILENO);
    close(saved_);
    saved_ = -1;
    std::string text;
    char buffer[4096];
    off_t at = 0;
    for (;;) {
      const ssize_t n = pread(sinkFd(), buffer, sizeof buffer, at);
      if (n < 0 && errno == EINTR) continue;
      if (n <= 0) break;
      text.append(buffer, size_t(n));
      at += n;
    }
    std::istringstream in(text);
    for (std::string line; std::getline(in, line);)
      if (!line.empty()) lines_.push_back(line);
  }
  // One in-memory file for every capture of the process (emptied at each): no file system to
  // fill or to be missing, and no file opened per decode on the per-frame path. Where memfd is
  // refused (a sandbox without it), a temporary file kept open instead; a failure is not kept,
  // the next capture tries again (-1: this capture is off). Called under mutex().
  static int sinkFd() {
    static int fd = -1;
    if (fd < 0) fd = memfd_create("cnnsvo-decoder-stderr", MFD_CLOEXEC);
    if (fd < 0)
      if (FILE* file = std::tmpfile()) fd = fileno(file);  // open for the process's life
    return fd;
  }
  static std::mutex& mutex() {
    static std::mutex m;
    return m;
  }
  std::lock_guard<std::mutex> lock_;
  int saved_ = -1;
  bool reported_ = false;
  std::vector<std::string> lines_;
};

void requireCameraSize(std::uint32_t width, std::uint32_t height, const std::string& path, const std::string& field) {
  if (width > std::uint32_t(kMaxImageSide) || height > std::uint32_t(kMaxImageSide))
    throw InputError(path, field, "an image of at most " + sizeText(kMaxImageSide, kMaxImageSide) +
                                      " pixels (a camera image), found " + std::to_string(width) + "x" +
                                      std::to_string(height));
}

}  // namespace

cv::Mat decodeImageFile(const std::string& path, int flags, const std::string& field) {
  std::error_code ec;
  if (!std::filesystem::is_regular_file(path, ec)) throw InputError(path, field, "an existing image file");
  const std::vector<unsigned char> bytes = fileBytes(path, field);
  if (isPng(bytes)) checkPngChunks(bytes, path, field);
  // A header that states a huge image is refused before the decoder allocates it.
  if (const auto size = imageHeaderSize(bytes)) requireCameraSize(size->width, size->height, path, field);
  cv::Mat image;
  DecoderMessages decoder;
  try {
    if (!bytes.empty()) image = cv::imdecode(bytes, flags);
  } catch (const cv::Exception&) {
    // OpenCV's own limit (2^30 pixels) throws from a header imageHeaderSize does not read (PAM,
    // TIFF, WebP); its what() names no file and spans lines.
    throw InputError(path, field, "an image OpenCV can decode of at most " + sizeText(kMaxImageSide, kMaxImageSide) +
                                      " pixels (OpenCV refused its header)");
  }
  // A decoder that complained decoded damaged data, even where it returned an image (libjpeg
  // fills a truncated JPEG's missing rows with grey).
  if (const std::string said = decoder.errors(); !said.empty())
    throw InputError(path, field, "an undamaged image (its decoder says: " + said + ")");
  if (image.empty())
    throw InputError(path, field, "an image OpenCV can decode (png, jpg, pgm), file is corrupt");
  requireCameraSize(std::uint32_t(image.cols), std::uint32_t(image.rows), path, field);
  return image;
}

cv::Mat readImage(const std::string& path, bool color) {
  return decodeImageFile(path, color ? cv::IMREAD_COLOR : cv::IMREAD_GRAYSCALE);
}

cv::Mat fitImageToCamera(const cv::Mat& image, const geometry::PinholeCamera& camera,
                         const std::string& path) {
  const int w = camera.width(), h = camera.height();
  if (image.cols == w && image.rows == h) return image;
  if (image.cols > w && image.rows == h) return image(cv::Rect(0, 0, w, h)).clone();
  throw InputError(path, "image size",
                   sizeText(w, h) + " (camera size) or wider with the same height (cropped on "
                   "the right), found " + sizeText(image.cols, image.rows));
}

void writePng(const std::string& path, const cv::Mat& image, const std::string& what) {
  std::vector<unsigned char> png;
  bool encoded = false;
  try {
    encoded = cv::imencode(".png", image, png);
  } catch (const cv::Exception&) {
    encoded = false;
  }
  if (!encoded) throw InputError(path, what, "an image PNG can hold (8 or 16 bit, 1, 3 or 4 channels)");
  // A new or regular file is written beside its final name and renamed into place, so a write
  // that fails (a full disk) leaves an earlier file of that name as it was. Anything else (a
  // symlink, a device such as /dev/full) is written through, as it was asked: renaming over it
  // would replace the link or the device itself.
  namespace fs = std::filesystem;
  const fs::path final_path(path);
  std::error_code ec;
  const fs::file_type type = fs::symlink_status(final_path, ec).type();
  const bool replace = type == fs::file_type::not_found || type == fs::file_type::regular;
  // The process id in the temporary name: two programs writing one name do not share it.
  const fs::path target =
      replace ? final_path.parent_path() / (".writing-" + std::to_string(::getpid()) + "-" + final_path.filename().string())
              : final_path;
  if (replace) fs::remove(target, ec);  // a stale one (a killed run), a link included: not followed
  {
    std::ofstream out(target, std::ios::binary);
    if (!out) throw InputError(path, what, "a writable .png path");
    out.write(reinterpret_cast<const char*>(png.data()), static_cast<std::streamsize>(png.size()));
    out.close();
    if (!out) {
      if (replace) fs::remove(target, ec);
      throw InputError(path, what, "a complete write (is the disk full?)");
    }
  }
  if (!replace) return;
  fs::rename(target, final_path, ec);
  if (ec) {
    const std::string reason = ec.message();
    fs::remove(target, ec);
    throw InputError(path, what, "a path the written file can be moved to (" + reason + ")");
  }
}

}  // namespace cnnsvo::io
