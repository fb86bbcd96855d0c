cnnsvo_module(geometry
  SOURCES error.cpp geometry/so3.cpp geometry/se3.cpp geometry/pinhole_camera.cpp
  DEPS Eigen3::Eigen)

cnnsvo_module(io
  SOURCES io/text_table.cpp io/camera_files.cpp io/trajectory_io.cpp io/image_loading.cpp
          io/depth_map_io.cpp io/dataset.cpp io/kitti_dataset.cpp io/robotcar_dataset.cpp
          io/tum_dataset.cpp io/euroc_dataset.cpp io/folder_dataset.cpp
  DEPS cnnsvo_geometry yaml-cpp ${OpenCV_LIBS})

cnnsvo_module(eval
  SOURCES eval/association.cpp eval/alignment.cpp eval/metrics.cpp eval/kitti_segments.cpp
          eval/report.cpp eval/trajectory_plot.cpp
  DEPS cnnsvo_geometry cnnsvo_io nlohmann_json::nlohmann_json ${OpenCV_LIBS})

cnnsvo_module(synth
  SOURCES synth/parametric_path.cpp
  DEPS cnnsvo_geometry)

# Depth predictors. The network core (gpu, kernels, graph, weights) stays free of OpenCV; the
# predictor backends here may use it (resizing, the simulated network).
cnnsvo_module(depth
  SOURCES depth/depth_predictor.cpp depth/simulated_depth.cpp
  DEPS cnnsvo_geometry ${OpenCV_LIBS})
