#pragma once
// SPIR-V of shaders/*.comp, compiled by glslangValidator at build time and embedded in the
// library (cmake/EmbedShaders.cmake); no file is read at run time.
#include <cstdint>
#include <span>
#include <string>
#include <string_view>
#include <vector>

namespace cnnsvo::gpu {

// The words of shader `name` (file name without ".comp"); throws std::out_of_range naming the
// known shaders when there is none.
std::span<const std::uint32_t> shaderSpirv(std::string_view name);
std::vector<std::string> shaderNames();

}  // namespace cnnsvo::gpu
