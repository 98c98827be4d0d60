# engine: the Vulkan compute layer. Knows Vulkan only (no surfels, OpenCV or Eigen).
add_library(semsuper_engine STATIC
  src/error.cpp
  src/context.cpp
  src/buffer.cpp
  src/image.cpp
  src/kernel.cpp
  src/recorder.cpp)
add_library(semsuper::engine ALIAS semsuper_engine)
set_target_properties(semsuper_engine PROPERTIES EXPORT_NAME engine OUTPUT_NAME semsuper_engine)
target_include_directories(semsuper_engine PUBLIC
  "$<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include>" "$<INSTALL_INTERFACE:${CMAKE_INSTALL_INCLUDEDIR}>")
# Vulkan types appear in the public headers, so Vulkan is part of the interface.
target_link_libraries(semsuper_engine PUBLIC Vulkan::Vulkan PRIVATE semsuper_warnings)
target_compile_features(semsuper_engine PUBLIC cxx_std_20)

install(TARGETS semsuper_engine EXPORT semsuperTargets ARCHIVE DESTINATION ${CMAKE_INSTALL_LIBDIR})
install(DIRECTORY include/ DESTINATION ${CMAKE_INSTALL_INCLUDEDIR})
