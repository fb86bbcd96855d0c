# The build's version (git commit), regenerated at every build: --version of every program and
# the "version" field of the JSON outputs, so that a figure names the build that measured it.
set(CNNSVO_GENERATED_DIR ${CMAKE_CURRENT_BINARY_DIR}/generated)
add_custom_target(cnnsvo_build_version
  COMMAND ${CMAKE_COMMAND} -DSOURCE_DIR=${CMAKE_SOURCE_DIR} -DOUT=${CNNSVO_GENERATED_DIR}/build_version.hpp
          -P ${CMAKE_SOURCE_DIR}/cmake/BuildVersion.cmake
  BYPRODUCTS ${CNNSVO_GENERATED_DIR}/build_version.hpp
  COMMENT "build version")

add_executable(cnnsvo-eval cnnsvo_eval.cpp)
target_link_libraries(cnnsvo-eval PRIVATE cnnsvo_eval CLI11::CLI11)

# A dataset through the System and its evaluation: shared by cnnsvo and cnnsvo-suite.
add_library(cnnsvo_app_runs STATIC system_run.cpp)
target_link_libraries(cnnsvo_app_runs PUBLIC cnnsvo_pipeline cnnsvo_eval cnnsvo_io)

add_executable(cnnsvo cnnsvo_main.cpp)
target_link_libraries(cnnsvo PRIVATE cnnsvo_app_runs cnnsvo_synth cnnsvo_depth
                      CLI11::CLI11 nlohmann_json::nlohmann_json)

add_executable(cnnsvo-synth cnnsvo_synth.cpp)
target_link_libraries(cnnsvo-synth PRIVATE cnnsvo_synth CLI11::CLI11)

add_executable(cnnsvo-depth cnnsvo_depth.cpp)
target_link_libraries(cnnsvo-depth PRIVATE cnnsvo_depth cnnsvo_depth_vulkan cnnsvo_io CLI11::CLI11)

# The benchmark must run on a GPU machine with nothing but a Vulkan loader installed: only the
# network core (Vulkan + standard library), header-only CLI11/JSON, and the C++ runtime linked
# statically. `ldd cnnsvo-bench-depth` shows libvulkan.so.1, libc, libm and the loader.
add_executable(cnnsvo-bench-depth cnnsvo_bench_depth.cpp)
target_link_libraries(cnnsvo-bench-depth PRIVATE cnnsvo_depth_vulkan CLI11::CLI11)
target_link_options(cnnsvo-bench-depth PRIVATE -static-libstdc++ -static-libgcc)

add_executable(cnnsvo-bench-tracking cnnsvo_bench_tracking.cpp)
target_link_libraries(cnnsvo-bench-tracking PRIVATE cnnsvo_mapping cnnsvo_depth cnnsvo_eval cnnsvo_synth CLI11::CLI11
                      nlohmann_json::nlohmann_json)

add_executable(cnnsvo-bench-mapping cnnsvo_bench_mapping.cpp)
target_link_libraries(cnnsvo-bench-mapping PRIVATE cnnsvo_mapping cnnsvo_depth cnnsvo_synth CLI11::CLI11
                      nlohmann_json::nlohmann_json)

add_executable(cnnsvo-convergence cnnsvo_convergence.cpp)
target_link_libraries(cnnsvo-convergence PRIVATE cnnsvo_mapping cnnsvo_depth cnnsvo_eval cnnsvo_synth cnnsvo_io
                      CLI11::CLI11 nlohmann_json::nlohmann_json)

add_executable(cnnsvo-convert cnnsvo_convert.cpp)
target_link_libraries(cnnsvo-convert PRIVATE cnnsvo_tf CLI11::CLI11)

# The default suite is built into the program (it must run from any folder).
file(READ ${CMAKE_SOURCE_DIR}/suites/default.yaml CNNSVO_DEFAULT_SUITE_YAML)
set_property(DIRECTORY APPEND PROPERTY CMAKE_CONFIGURE_DEPENDS ${CMAKE_SOURCE_DIR}/suites/default.yaml)
configure_file(default_suite.hpp.in ${CNNSVO_GENERATED_DIR}/default_suite.hpp @ONLY)
add_executable(cnnsvo-suite cnnsvo_suite.cpp)
target_compile_definitions(cnnsvo-suite PRIVATE CNNSVO_DEFAULT_DATA_DIR="${CNNSVO_DATA_DIR}")
target_link_libraries(cnnsvo-suite PRIVATE cnnsvo_app_runs cnnsvo_synth cnnsvo_depth yaml-cpp
                      CLI11::CLI11 nlohmann_json::nlohmann_json)

# Every program parses its command line through command_line.hpp, which reads the version.
foreach(program cnnsvo cnnsvo-eval cnnsvo-synth cnnsvo-depth cnnsvo-bench-depth cnnsvo-bench-tracking
        cnnsvo-bench-mapping cnnsvo-convergence cnnsvo-convert cnnsvo-suite)
  add_dependencies(${program} cnnsvo_build_version)
  target_include_directories(${program} PRIVATE ${CNNSVO_GENERATED_DIR})
endforeach()
