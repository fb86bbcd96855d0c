#include "cnnsvo/gpu/shaders.hpp"

#include <cstddef>
#include <stdexcept>

namespace cnnsvo::gpu {

namespace detail {
struct EmbeddedShader {
  const char* name;
  const std::uint32_t* words;
  std::size_t count;
};
extern const EmbeddedShader kEmbeddedShaders[];
extern const std::size_t kEmbeddedShaderCount;
}  // namespace detail

std::span<const std::uint32_t> shaderSpirv(std::string_view name) {
  for (std::size_t i = 0; i < detail::kEmbeddedShaderCount; ++i)
    if (name == detail::kEmbeddedShaders[i].name)
      return {detail::kEmbeddedShaders[i].words, detail::kEmbeddedShaders[i].count};
  std::string known;
  for (const auto& n : shaderNames()) known += (known.empty() ? "" : ", ") + n;
  throw std::out_of_range("no embedded shader '" + std::string(name) + "' (have: " + known + ")");
}

std::vector<std::string> shaderNames() {
  std::vector<std::string> v;
  for (std::size_t i = 0; i < detail::kEmbeddedShaderCount; ++i)
    v.emplace_back(detail::kEmbeddedShaders[i].name);
  return v;
}

}  // namespace cnnsvo::gpu
