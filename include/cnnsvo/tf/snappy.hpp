#pragma once
// Decompression of the raw Snappy format (https://github.com/google/snappy/blob/main/format_description.txt),
// the block compression LevelDB tables (and so TensorFlow's .index files) may use: a varint
// with the uncompressed length, then literals and back-references of 1, 2 or 4 offset bytes.
#include <string>
#include <string_view>

namespace cnnsvo::tf {

// Throws InputError naming `source` on a truncated stream, a back-reference before the start
// of the output, or an output whose length differs from the declared one.
std::string snappyDecompress(std::string_view compressed, const std::string& source);

}  // namespace cnnsvo::tf
