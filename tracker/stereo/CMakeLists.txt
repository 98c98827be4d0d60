# stereo: depth from a rectified (or OpenCV-rectified) stereo pair with OpenCV's SGBM, for
# recordings without depth maps. Host-side; reads and writes through io.
add_library(semsuper_stereo STATIC src/calibration.cpp src/disparity.cpp src/stereo_params.cpp)
add_library(semsuper::stereo ALIAS semsuper_stereo)
set_target_properties(semsuper_stereo PROPERTIES EXPORT_NAME stereo)
target_include_directories(semsuper_stereo PUBLIC
  "$<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include>" "$<INSTALL_INTERFACE:${CMAKE_INSTALL_INCLUDEDIR}>")
target_link_libraries(semsuper_stereo PUBLIC semsuper::io PRIVATE opencv_core opencv_imgproc opencv_calib3d semsuper_warnings)
install(TARGETS semsuper_stereo EXPORT semsuperTargets ARCHIVE DESTINATION ${CMAKE_INSTALL_LIBDIR})
install(DIRECTORY include/ DESTINATION ${CMAKE_INSTALL_INCLUDEDIR})
