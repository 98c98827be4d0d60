# pipeline: the run every front end drives (`semsuper track`, bench, demo, the ROS node, Python):
# frames from an io::FrameSource through the segmentation stage and the tracker, the points
# followed (TrackFollower) and scored, the `--cycle` backward pass, summary.json, and tracker
# parameters from presets, configuration files and KEY=VALUE texts. Needs no ROS and no CLI.
add_library(semsuper_pipeline STATIC
  src/config.cpp
  src/params.cpp
  src/convert.cpp
  src/follower.cpp
  src/frame_tracker.cpp
  src/run.cpp
  src/cycle.cpp
  src/input.cpp
  src/summary.cpp
  src/segmentation_stage.cpp)
add_library(semsuper::pipeline ALIAS semsuper_pipeline)
set_target_properties(semsuper_pipeline PROPERTIES EXPORT_NAME pipeline)
target_include_directories(semsuper_pipeline PUBLIC
  "$<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include>" "$<INSTALL_INTERFACE:${CMAKE_INSTALL_INCLUDEDIR}>")
target_link_libraries(semsuper_pipeline
  PUBLIC semsuper::tracker semsuper::tool semsuper::stereo semsuper::segmentation semsuper::io semsuper::eval
  PRIVATE yaml-cpp $<BUILD_INTERFACE:nlohmann_json::nlohmann_json> semsuper_warnings)
install(TARGETS semsuper_pipeline EXPORT semsuperTargets ARCHIVE DESTINATION ${CMAKE_INSTALL_LIBDIR})
install(DIRECTORY include/ DESTINATION ${CMAKE_INSTALL_INCLUDEDIR})
