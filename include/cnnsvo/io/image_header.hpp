#pragma once
// An image file's size read from its header, before anything is decoded: so that a file that
// claims a huge image is refused without allocating it (OpenCV's own limit is 2^30 pixels,
// 4 GB of colour).
#include <cstdint>
#include <optional>
#include <vector>

namespace cnnsvo::io {

struct ImageHeaderSize {
  std::uint32_t width = 0, height = 0;
};

// The width and height a PNG (IHDR), JPEG (its first SOF segment), binary or ASCII PNM (P1-P6:
// PBM, PGM, PPM) or BMP (its info header) states, or nothing for another format or a header too
// short or malformed to say (the decoder then refuses the file, or it is measured once decoded).
std::optional<ImageHeaderSize> imageHeaderSize(const std::vector<unsigned char>& bytes);

// Whether the bytes start with the PNG signature.
bool isPng(const std::vector<unsigned char>& bytes);

}  // namespace cnnsvo::io
