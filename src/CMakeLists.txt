# The typed input error every module throws (standard library only).
cnnsvo_module(error SOURCES error.cpp)

cnnsvo_module(geometry
  SOURCES geometry/so3.cpp geometry/se3.cpp geometry/pinhole_camera.cpp
  DEPS cnnsvo_error Eigen3::Eigen)

cnnsvo_module(image
  SOURCES image/image_pyramid.cpp image/feature_detection.cpp
  DEPS cnnsvo_geometry ${OpenCV_LIBS})

cnnsvo_module(map
  SOURCES map/frame.cpp map/point.cpp map/map.cpp
  DEPS cnnsvo_image cnnsvo_geometry)

cnnsvo_module(config
  SOURCES config/vo_parameters.cpp
  DEPS cnnsvo_error yaml-cpp)

cnnsvo_module(tracking
  SOURCES tracking/sparse_image_alignment.cpp tracking/feature_alignment.cpp
          tracking/affine_warp.cpp tracking/pose_optimizer.cpp tracking/keyframe_selection.cpp
          tracking/matcher.cpp tracking/reprojector.cpp tracking/structure_optimizer.cpp
          tracking/tracking_quality.cpp tracking/frame_handler.cpp tracking/tracking_only.cpp
          tracking/klt_homography_init.cpp tracking/detector_options.cpp
  DEPS cnnsvo_map cnnsvo_config opencv_video opencv_calib3d)

cnnsvo_module(io
  SOURCES io/text_table.cpp io/camera_files.cpp io/trajectory_io.cpp io/image_header.cpp io/image_loading.cpp
          io/depth_map_io.cpp io/dataset.cpp io/kitti_dataset.cpp io/robotcar_dataset.cpp
          io/tum_dataset.cpp io/euroc_dataset.cpp io/folder_dataset.cpp
  DEPS cnnsvo_geometry yaml-cpp ZLIB::ZLIB ${OpenCV_LIBS})

cnnsvo_module(eval
  SOURCES eval/association.cpp eval/alignment.cpp eval/metrics.cpp eval/kitti_segments.cpp
          eval/report.cpp eval/trajectory_plot.cpp eval/convergence_plot.cpp eval/error_plot.cpp eval/plot_file.cpp
  DEPS cnnsvo_geometry cnnsvo_io nlohmann_json::nlohmann_json ${OpenCV_LIBS})

cnnsvo_module(synth
  SOURCES synth/parametric_path.cpp synth/texture.cpp synth/street_scene.cpp synth/renderer.cpp
          synth/image_formation.cpp synth/synthetic_drive.cpp synth/sequence_writer.cpp
          synth/builtin_drive.cpp
  DEPS cnnsvo_geometry cnnsvo_io nlohmann_json::nlohmann_json ${OpenCV_LIBS})

cnnsvo_module(mapping
  SOURCES mapping/seed.cpp mapping/epipolar_matcher.cpp mapping/depth_filter.cpp mapping/mapper.cpp mapping/vo_run.cpp
          mapping/bundle_adjustment.cpp mapping/reprojection_cost.cpp mapping/convergence_experiment.cpp
  DEPS cnnsvo_tracking Ceres::ceres)

cnnsvo_module(pipeline
  SOURCES pipeline/system.cpp
  DEPS cnnsvo_mapping cnnsvo_depth Threads::Threads)

# Network core (DESIGN.md): Vulkan and the C++ standard library only. kernels/ holds the C++
# twin of every shader in shaders/.
add_library(cnnsvo_kernels STATIC
  ${CMAKE_SOURCE_DIR}/kernels/conv2d.cpp ${CMAKE_SOURCE_DIR}/kernels/maxpool.cpp
  ${CMAKE_SOURCE_DIR}/kernels/upsample.cpp ${CMAKE_SOURCE_DIR}/kernels/input_prep.cpp
  ${CMAKE_SOURCE_DIR}/kernels/winograd.cpp)
target_include_directories(cnnsvo_kernels PUBLIC ${CMAKE_SOURCE_DIR})

include(${CMAKE_SOURCE_DIR}/cmake/EmbedShaders.cmake)
cnnsvo_embed_shaders(CNNSVO_EMBEDDED_SHADERS
  OUTPUT ${CMAKE_CURRENT_BINARY_DIR}/embedded_shaders.cpp
  SHADERS ${CMAKE_SOURCE_DIR}/shaders/conv2d.comp ${CMAKE_SOURCE_DIR}/shaders/maxpool.comp
          ${CMAKE_SOURCE_DIR}/shaders/upsample_nearest.comp
          ${CMAKE_SOURCE_DIR}/shaders/input_prep.comp
          ${CMAKE_SOURCE_DIR}/shaders/winograd_input.comp
          ${CMAKE_SOURCE_DIR}/shaders/winograd_output.comp)
cnnsvo_module(gpu
  SOURCES gpu/context.cpp gpu/buffer.cpp gpu/shaders.cpp gpu/pipeline.cpp gpu/command.cpp
          gpu/ops.cpp ${CNNSVO_EMBEDDED_SHADERS}
  DEPS cnnsvo_kernels Vulkan::Vulkan)

# The network core's graph, weights and disparity conversion: standard library and
# header-only JSON only, so the benchmark binary runs where nothing but Vulkan is installed.
cnnsvo_module(depth_core
  SOURCES depth/monodepth_graph.cpp depth/network_weights.cpp depth/disparity_to_depth.cpp
          depth/network_plan.cpp depth/cpu_network.cpp depth/twin_comparison.cpp
  DEPS cnnsvo_error cnnsvo_kernels nlohmann_json::nlohmann_json)

# The "vulkan" backend: the graph recorded into one command sequence (network core: Vulkan and
# the C++ standard library only, like depth_core).
cnnsvo_module(depth_vulkan
  SOURCES depth/vulkan_network.cpp
  DEPS cnnsvo_depth_core cnnsvo_gpu)

# Depth predictors. The network core (gpu, kernels, graph, weights) stays free of OpenCV; the
# predictor backends here may use it (resizing, the simulated network).
cnnsvo_module(depth
  SOURCES depth/depth_predictor.cpp depth/simulated_depth.cpp depth/network_depth_predictor.cpp
          depth/predictor_factory.cpp
  DEPS cnnsvo_depth_core cnnsvo_depth_vulkan cnnsvo_geometry ${OpenCV_LIBS})

# Reading the authors' TensorFlow files without TensorFlow: protobuf wire format, LevelDB
# tables (with Snappy and CRC-32C), tensor bundles, GraphDefs and SavedModels.
cnnsvo_module(tf
  SOURCES tf/protobuf_wire.cpp tf/crc32c.cpp tf/snappy.cpp tf/leveldb_table.cpp tf/tensor.cpp
          tf/tensor_bundle.cpp tf/graph_def.cpp tf/model_files.cpp tf/monodepth_conversion.cpp
  DEPS cnnsvo_error cnnsvo_depth_core)
