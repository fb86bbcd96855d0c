#pragma once
// A whole file's bytes (index tables and graphs are read at once); InputError naming it when it
// cannot be opened. Private to the tf module.
#include <fstream>
#include <iterator>
#include <string>

#include "cnnsvo/error.hpp"

namespace cnnsvo::tf::detail {

inline std::string readFileBytes(const std::string& path) {
  refuseFolder(path, "", "a readable file");
  std::ifstream in(path, std::ios::binary);
  if (!in) throw InputError(path, "", "a readable file");
  return {std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>()};
}

}  // namespace cnnsvo::tf::detail
