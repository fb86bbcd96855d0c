#pragma once
// "WxH" command-line sizes for the network programs (standard library only, so the benchmark
// binary stays free of OpenCV).
#include <string>
#include <utility>

#include "cnnsvo/error.hpp"

namespace cnnsvo::apps {

// Width and height of "512x256"; throws InputError(option, text, ...) for anything else.
inline std::pair<int, int> parseSize(const std::string& text, const std::string& option) {
  const auto x = text.find('x');
  try {
    if (x != std::string::npos) {
      size_t used_w = 0, used_h = 0;
      const int w = std::stoi(text.substr(0, x), &used_w);
      const int h = std::stoi(text.substr(x + 1), &used_h);
      if (used_w == x && used_h == text.size() - x - 1 && w > 0 && h > 0) return {w, h};
    }
  } catch (const std::exception&) {
  }
  throw InputError(option, text, "a size WIDTHxHEIGHT such as 512x256");
}

}  // namespace cnnsvo::apps
