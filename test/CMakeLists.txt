find_package(GTest REQUIRED)
include(GoogleTest)

# cnnsvo_test(NAME SOURCES ... DEPS ...): one GoogleTest executable per module suite.
function(cnnsvo_test name)
  cmake_parse_arguments(T "" "" "SOURCES;DEPS" ${ARGN})
  add_executable(${name} ${T_SOURCES})
  target_link_libraries(${name} PRIVATE ${T_DEPS} GTest::gtest GTest::gtest_main)
  target_compile_definitions(${name} PRIVATE
    CNNSVO_DATA_DIR="${CNNSVO_DATA_DIR}"
    CNNSVO_BIN_DIR="${CMAKE_BINARY_DIR}/bin")
  set_target_properties(${name} PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/test)
  gtest_discover_tests(${name} DISCOVERY_TIMEOUT 60)
endfunction()

cnnsvo_test(test_geometry SOURCES test_geometry.cpp DEPS cnnsvo_geometry)
cnnsvo_test(test_trajectory_io SOURCES test_trajectory_io.cpp DEPS cnnsvo_io)
cnnsvo_test(test_io_datasets SOURCES test_io_datasets.cpp DEPS cnnsvo_io)
cnnsvo_test(test_eval SOURCES test_eval.cpp DEPS cnnsvo_eval)
cnnsvo_test(test_apps SOURCES test_apps.cpp DEPS cnnsvo_eval)
add_dependencies(test_apps cnnsvo cnnsvo-eval cnnsvo-suite cnnsvo-bench-tracking cnnsvo-bench-depth cnnsvo-convergence cnnsvo-synth cnnsvo-depth)
# FAST (features2d) judges the rendered texture.
cnnsvo_test(test_synth SOURCES test_synth.cpp DEPS cnnsvo_synth opencv_features2d)
add_dependencies(test_synth cnnsvo-synth)
cnnsvo_test(test_depth SOURCES test_depth.cpp DEPS cnnsvo_depth)
cnnsvo_test(test_network_core SOURCES test_network_core.cpp DEPS cnnsvo_depth_core)
cnnsvo_test(test_kernels SOURCES test_kernels.cpp DEPS cnnsvo_kernels)
cnnsvo_test(test_gpu SOURCES test_gpu.cpp DEPS cnnsvo_gpu)
cnnsvo_test(test_image SOURCES test_image.cpp DEPS cnnsvo_image)
cnnsvo_test(test_tracking SOURCES test_tracking.cpp DEPS cnnsvo_tracking cnnsvo_synth)
cnnsvo_test(test_network SOURCES test_network.cpp DEPS cnnsvo_depth_vulkan)
cnnsvo_test(test_depth_apps SOURCES test_depth_apps.cpp DEPS cnnsvo_io cnnsvo_gpu nlohmann_json::nlohmann_json)
add_dependencies(test_depth_apps cnnsvo-depth cnnsvo-bench-depth)
cnnsvo_test(test_feature_alignment SOURCES test_feature_alignment.cpp DEPS cnnsvo_tracking cnnsvo_image)
cnnsvo_test(test_pose_optimizer SOURCES test_pose_optimizer.cpp DEPS cnnsvo_tracking)
cnnsvo_test(test_motion_and_keyframes SOURCES test_motion_and_keyframes.cpp DEPS cnnsvo_tracking)
cnnsvo_test(test_input_prep SOURCES test_input_prep.cpp DEPS cnnsvo_kernels ${OpenCV_LIBS})
cnnsvo_test(test_frame_handler SOURCES test_frame_handler.cpp DEPS cnnsvo_tracking cnnsvo_mapping cnnsvo_synth cnnsvo_depth)
cnnsvo_test(test_mapping SOURCES test_mapping.cpp DEPS cnnsvo_mapping cnnsvo_synth cnnsvo_depth cnnsvo_eval)
cnnsvo_test(test_bundle_adjustment SOURCES test_bundle_adjustment.cpp DEPS cnnsvo_mapping)
cnnsvo_test(test_pipeline SOURCES test_pipeline.cpp DEPS cnnsvo_pipeline cnnsvo_synth cnnsvo_eval)
# ThreadSanitizer over the threaded part: the same suite with the sources of everything the
# three threads share compiled into it, instrumented: the pipeline (queue, System), the map, the
# tracker that reads it and the mapper that writes it (a write-back outside the map's lock is a
# race TSan only sees where both sides are instrumented). The other libraries (depth, synth,
# Ceres, OpenCV) stay uninstrumented; the archives' copies of these objects are not linked, their
# symbols being defined. Off with -DCNNSVO_TSAN=OFF where TSan cannot run.
if(CNNSVO_TSAN)
  set(tsan_sources "")
  foreach(module map tracking mapping pipeline)
    get_target_property(module_sources cnnsvo_${module} SOURCES)
    list(TRANSFORM module_sources PREPEND ${CMAKE_SOURCE_DIR}/src/)
    list(APPEND tsan_sources ${module_sources})
  endforeach()
  add_executable(test_pipeline_tsan test_pipeline.cpp ${tsan_sources})
  target_compile_options(test_pipeline_tsan PRIVATE -fsanitize=thread -g -O1)
  target_link_options(test_pipeline_tsan PRIVATE -fsanitize=thread)
  target_link_libraries(test_pipeline_tsan PRIVATE cnnsvo_mapping cnnsvo_depth cnnsvo_synth cnnsvo_eval
                        Threads::Threads GTest::gtest GTest::gtest_main)
  target_compile_definitions(test_pipeline_tsan PRIVATE CNNSVO_UNDER_TSAN CNNSVO_DATA_DIR="${CNNSVO_DATA_DIR}"
                             CNNSVO_BIN_DIR="${CMAKE_BINARY_DIR}/bin")
  set_target_properties(test_pipeline_tsan PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/test)
  gtest_discover_tests(test_pipeline_tsan TEST_PREFIX "tsan." DISCOVERY_TIMEOUT 60
                       PROPERTIES ENVIRONMENT "TSAN_OPTIONS=halt_on_error=1:exitcode=66")
endif()
cnnsvo_test(test_tf SOURCES test_tf.cpp DEPS cnnsvo_tf)
add_dependencies(test_tf cnnsvo-convert)
# Real KITTI frames with stereo depth by OpenCV's semi-global matcher (calib3d).
cnnsvo_test(test_real_images SOURCES test_real_images.cpp DEPS cnnsvo_mapping cnnsvo_depth cnnsvo_io opencv_calib3d)
