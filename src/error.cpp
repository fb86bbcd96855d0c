#include "cnnsvo/error.hpp"

#include <filesystem>
#include <system_error>

namespace cnnsvo {

namespace {
std::string composeMessage(const std::string& source, const std::string& field,
                           const std::string& expected) {
  std::string msg = source;
  if (!field.empty()) msg += ": " + field;
  msg += ": expected " + expected;
  return msg;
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

}  // namespace cnnsvo
