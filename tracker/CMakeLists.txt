# tracker: the method (preprocessing, later surfel map, ED graph, energy terms, solver, fusion).
# Each kernel has a typed wrapper and a CPU reference with the same parameters.
add_library(semsuper_tracker STATIC
  src/camera.cpp
  src/preprocess.cpp
  src/preprocess_reference.cpp
  src/reduction.cpp
  src/params.cpp
  src/param_table.cpp
  src/ed_graph.cpp
  src/surfel_kernels.cpp
  src/surfel_kernels_reference.cpp
  src/semantic_kernels.cpp
  src/semantic_reference.cpp
  src/splat_kernels.cpp
  src/splat_reference.cpp
  src/render_loss_reference.cpp
  src/render_loss_kernels.cpp
  src/solver.cpp
  src/tracker.cpp)
add_library(semsuper::tracker ALIAS semsuper_tracker)
set_target_properties(semsuper_tracker PROPERTIES EXPORT_NAME tracker)
target_include_directories(semsuper_tracker PUBLIC
  "$<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include>" "$<INSTALL_INTERFACE:${CMAKE_INSTALL_INCLUDEDIR}>")
# Public headers expose engine types and glm; the shader table and Eigen are implementation details.
target_link_libraries(semsuper_tracker
  PUBLIC semsuper::engine glm::glm
  PRIVATE semsuper::shaders Eigen3::Eigen semsuper_warnings)

install(TARGETS semsuper_tracker EXPORT semsuperTargets ARCHIVE DESTINATION ${CMAKE_INSTALL_LIBDIR})
install(DIRECTORY include/ DESTINATION ${CMAKE_INSTALL_INCLUDEDIR})
