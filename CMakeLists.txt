cmake_minimum_required(VERSION 3.22)
project(cnnsvo VERSION 0.1.0 LANGUAGES CXX)

# Release by default: the VO and the network are far too slow unoptimized.
if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "Build type" FORCE)
endif()

set(CMAKE_CXX_STANDARD 20)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)
set(CMAKE_RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/bin)

option(CNNSVO_WERROR "Treat warnings as errors (on in CI)" OFF)
option(CNNSVO_BUILD_TESTS "Build the GoogleTest suites" ON)
option(CNNSVO_TSAN "Also build the pipeline suite with ThreadSanitizer (test_pipeline_tsan)" ON)
set(CNNSVO_DATA_DIR "${CMAKE_SOURCE_DIR}/../shared/data" CACHE PATH
    "Reference data (KITTI/RobotCar ground truth, trajectories, images); tests skip where absent")

add_compile_options(-Wall -Wextra -Wpedantic)
if(CMAKE_CXX_COMPILER_ID STREQUAL "GNU" AND CMAKE_CXX_COMPILER_VERSION VERSION_LESS 13)
  # GCC 12 reports false -Wrestrict on std::string concatenation at -O3 (GCC bug 105329).
  add_compile_options(-Wno-restrict)
endif()
if(CNNSVO_WERROR)
  add_compile_options(-Werror)
endif()

find_package(Eigen3 3.3 REQUIRED NO_MODULE)
find_package(OpenCV REQUIRED COMPONENTS core imgproc imgcodecs features2d video calib3d)
find_package(yaml-cpp REQUIRED)
find_package(nlohmann_json 3.2 REQUIRED)
find_package(CLI11 REQUIRED)
find_package(Threads REQUIRED)
find_package(Vulkan REQUIRED)
find_package(Ceres REQUIRED)
find_package(ZLIB REQUIRED)  # crc32 for the PNG chunks (OpenCV's libpng depends on it anyway)
find_program(GLSLANG_VALIDATOR glslangValidator REQUIRED DOC "GLSL -> SPIR-V compiler (glslang-tools)")

# One static library per module (DESIGN.md); dependencies point down the table.
function(cnnsvo_module name)
  cmake_parse_arguments(M "" "" "SOURCES;DEPS" ${ARGN})
  add_library(cnnsvo_${name} STATIC ${M_SOURCES})
  target_include_directories(cnnsvo_${name} PUBLIC ${CMAKE_SOURCE_DIR}/include)
  target_link_libraries(cnnsvo_${name} PUBLIC ${M_DEPS})
endfunction()

add_subdirectory(src)
add_subdirectory(apps)

if(CNNSVO_BUILD_TESTS)
  enable_testing()
  add_subdirectory(test)
endif()
