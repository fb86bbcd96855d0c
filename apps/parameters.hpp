#pragma once
// The VO parameters a program runs with: a named set (--params), overridden by a YAML file
// (--config) when given; unknown keys are warned about on stderr under the program's name.
#include <iostream>
#include <string>
#include <vector>

#include "cnnsvo/config/vo_parameters.hpp"

namespace cnnsvo::apps {

inline config::VoParameters loadParameters(const std::string& name, const std::string& yaml,
                                           const std::string& program) {
  config::VoParameters params = config::namedParameters(name);
  if (yaml.empty()) return params;
  std::vector<std::string> warnings;
  params = config::loadVoParameters(yaml, params, warnings);
  for (const auto& w : warnings) std::cerr << program << ": warning: " << w << '\n';
  return params;
}

}  // namespace cnnsvo::apps
