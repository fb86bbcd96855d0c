#include "cnnsvo/error.hpp"

#include <filesystem>
#include <fstream>
#include <system_error>

namespace cnnsvo {

namespace {
// Control characters written as \xNN: a value quoted from a broken file (a NUL byte, a line
// break) would otherwise cut the message short or break its one line. UTF-8 stays as it is.
std::string printable(const std::string& text) {
  std::string out;
  for (const char c : text) {
    const auto u = static_cast<unsigned char>(c);
    if (u >= 0x20 && u != 0x7f) {
      out += c;
    } else {
      static const char* hex = "0123456789abcdef";
      out += "\\x";
      out += hex[u >> 4];
      out += hex[u & 15];
    }
  }
  return out;
}

std::string composeMessage(const std::string& source, const std::string& field,
                           const std::string& expected) {
  std::string msg = source;
  if (!field.empty()) msg += ": " + field;
  msg += ": expected " + expected;
  return printable(msg);
}
}  // namespace

InputError::InputError(std::string source, std::string field, std::string expected)
    : std::runtime_error(composeMessage(source, field, expected)),
      source_(std::move(source)),
      field_(std::move(field)),
      expected_(std::move(expected)) {}

void refuseFolder(const std::string& path, const std::string& field, const std::string& expected) {
  std::error_code ec;
  if (std::filesystem::is_directory(path, ec)) throw InputError(path, field, expected + ", found a folder");
}

std::string readInputFile(const std::string& path, const std::string& expected, std::size_t max_bytes) {
  refuseFolder(path, "", expected);
  std::ifstream in(path, std::ios::binary);
  if (!in) throw InputError(path, "", expected);
  std::string text;
  char buffer[1 << 16];
  while (in.read(buffer, sizeof buffer) || in.gcount() > 0) {
    text.append(buffer, std::size_t(in.gcount()));
    if (text.size() > max_bytes)
      throw InputError(path, "size", expected + " of at most " + std::to_string(max_bytes >> 20) + " MiB");
  }
  if (in.bad()) throw InputError(path, "", expected + " (the read failed)");
  return text;
}

}  // namespace cnnsvo
