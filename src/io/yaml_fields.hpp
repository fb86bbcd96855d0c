#pragma once
// Typed reading of one YAML key with an InputError naming the file and key (camera files,
// EuRoC sensor.yaml).
#include <yaml-cpp/yaml.h>

#include <string>

#include "cnnsvo/error.hpp"

namespace cnnsvo::io::detail {

template <typename T>
T requireYamlKey(const YAML::Node& root, const std::string& path, const std::string& key,
                 const std::string& expected) {
  const YAML::Node node = root[key];
  if (!node) throw InputError(path, key, expected + " (key missing)");
  try {
    return node.as<T>();
  } catch (const YAML::Exception&) {
    throw InputError(path, key, expected + ", found '" + YAML::Dump(node) + "'");
  }
}

}  // namespace cnnsvo::io::detail
