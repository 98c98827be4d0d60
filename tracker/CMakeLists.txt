# tracker: the method. One name per kernel X: include/semsuper/tracker/X.h (wrapper and reference
# declarations), src/X.cpp (wrapper), src/X_reference.cpp (CPU reference), shaders/X.comp,
# tests/gpu/test_X.cpp. One component per energy term in src/terms/; the frame's stages in
# tracker.cpp (ingest, preprocess, solve, commit), solver.cpp (Gauss-Newton / LM / Adam) over
# normal_equations.cpp, linear_solve.cpp (the step's linear solve behind linear_solver.h: CG,
# linear_solver_cg.cpp, or sparse Cholesky, linear_solver_direct.cpp) and regularisers.cpp, and
# fusion.cpp.
add_library(semsuper_tracker STATIC
  src/camera.cpp
  src/params.cpp
  src/param_table.cpp
  src/ed_graph.cpp
  src/surfel_map.cpp
  src/semantics.cpp
  src/preprocess.cpp
  src/preprocess_reference.cpp
  src/partial_sums.cpp
  src/frame_attributes.cpp
  src/frame_attributes_reference.cpp
  src/icp_terms.cpp
  src/icp_terms_reference.cpp
  src/warp_surfels.cpp
  src/warp_surfels_reference.cpp
  src/fusion_index_map.cpp
  src/fusion_index_map_reference.cpp
  src/fusion_merge.cpp
  src/fusion_merge_reference.cpp
  src/fusion_compact.cpp
  src/fusion_compact_reference.cpp
  src/nearest_boundary.cpp
  src/nearest_boundary_reference.cpp
  src/morph_terms.cpp
  src/morph_terms_reference.cpp
  src/splat_renderer.cpp
  src/splat_renderer_reference.cpp
  src/point_splat.cpp
  src/point_splat_reference.cpp
  src/render_loss.cpp
  src/render_loss_reference.cpp
  src/terms/energy_term.cpp
  src/terms/icp_term.cpp
  src/terms/morph_term.cpp
  src/terms/render_term.cpp
  src/terms/flow_term.cpp
  src/flow_terms.cpp
  src/flow_terms_reference.cpp
  src/optical_flow.cpp
  src/deformation_params.cpp
  src/regularisers.cpp
  src/normal_equations.cpp
  src/linear_solve.cpp
  src/linear_solver_cg.cpp
  src/linear_solver_direct.cpp
  src/solver.cpp
  src/surfel_model.cpp
  src/fusion.cpp
  src/frame_ingest.cpp
  src/tracker.cpp)
add_library(semsuper::tracker ALIAS semsuper_tracker)
set_target_properties(semsuper_tracker PROPERTIES EXPORT_NAME tracker)
target_include_directories(semsuper_tracker PUBLIC
  "$<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include>" "$<INSTALL_INTERFACE:${CMAKE_INSTALL_INCLUDEDIR}>")
# Public headers expose engine types and glm; the shader table, Eigen and io (the parameter
# table's parsing, io/param_table.h) are implementation details.
target_link_libraries(semsuper_tracker
  PUBLIC semsuper::engine glm::glm
  PRIVATE semsuper::shaders semsuper::io Eigen3::Eigen opencv_core opencv_video
          $<BUILD_INTERFACE:nlohmann_json::nlohmann_json> semsuper_warnings)

install(TARGETS semsuper_tracker EXPORT semsuperTargets ARCHIVE DESTINATION ${CMAKE_INSTALL_LIBDIR})
install(DIRECTORY include/ DESTINATION ${CMAKE_INSTALL_INCLUDEDIR})
add_subdirectory(segmentation)
add_subdirectory(stereo)
add_subdirectory(tool)
add_subdirectory(pipeline)
