#pragma once
// Typed error for bad input: every message names the file (or source), the field and what
// was expected, so an app can print it on one line and exit non-zero (DESIGN.md, Conventions).
#include <stdexcept>
#include <cstddef>
#include <string>

namespace cnnsvo {

class InputError : public std::runtime_error {
 public:
  // source: file path, optionally with ":line"; field: the key/column/value at fault;
  // expected: what a valid input would have had there.
  InputError(std::string source, std::string field, std::string expected);

  const std::string& source() const { return source_; }
  const std::string& field() const { return field_; }
  const std::string& expected() const { return expected_; }

 private:
  std::string source_, field_, expected_;
};

// Throws InputError(path, field, expected + ", found a folder") when `path` is a folder: a
// stream opens a folder and then fails its first read with a message that names nothing.
void refuseFolder(const std::string& path, const std::string& field, const std::string& expected);

// The whole of a small input file (a YAML file): InputError(path, "", expected) where it is a
// folder or cannot be read, InputError(path, "size", ...) past max_bytes. A stream with no end
// (/dev/zero given as a config) is refused there instead of read until memory runs out.
constexpr std::size_t kMaxYamlBytes = std::size_t(16) << 20;
std::string readInputFile(const std::string& path, const std::string& expected, std::size_t max_bytes);

}  // namespace cnnsvo
