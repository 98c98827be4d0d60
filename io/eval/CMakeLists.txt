# eval: scores of tracks (reprojection error) and segmentations (F1, Hausdorff), shared by
# `semsuper eval` and the tracker's own summaries. Host-side.
add_library(semsuper_eval STATIC src/track_metrics.cpp src/segmentation_metrics.cpp src/tool_metrics.cpp)
add_library(semsuper::eval ALIAS semsuper_eval)
set_target_properties(semsuper_eval PROPERTIES EXPORT_NAME eval)
target_include_directories(semsuper_eval PUBLIC
  "$<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include>" "$<INSTALL_INTERFACE:${CMAKE_INSTALL_INCLUDEDIR}>")
target_link_libraries(semsuper_eval PUBLIC semsuper::io semsuper::kinematics PRIVATE opencv_core opencv_imgproc semsuper_warnings)
install(TARGETS semsuper_eval EXPORT semsuperTargets ARCHIVE DESTINATION ${CMAKE_INSTALL_LIBDIR})
install(DIRECTORY include/ DESTINATION ${CMAKE_INSTALL_INCLUDEDIR})
