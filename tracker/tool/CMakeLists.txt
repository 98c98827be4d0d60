# tool: the method's tool half, on the host (docs/tools.md). The particle filter that corrects
# the reported kinematics against the tool class of the segmentation, the tool's surface as
# discs (rendering, the silhouette that keeps the tool out of the tissue), and the per-frame
# stage of a run (ToolRun). The tool model and its forward kinematics are io/kinematics.
add_library(semsuper_tool STATIC src/particle_filter.cpp src/tool_likelihood.cpp src/tool_surface.cpp src/tool_run.cpp
            src/tool_params.cpp)
add_library(semsuper::tool ALIAS semsuper_tool)
set_target_properties(semsuper_tool PROPERTIES EXPORT_NAME tool)
target_include_directories(semsuper_tool PUBLIC
  "$<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include>" "$<INSTALL_INTERFACE:${CMAKE_INSTALL_INCLUDEDIR}>")
target_link_libraries(semsuper_tool PUBLIC semsuper::kinematics semsuper::tracker Eigen3::Eigen
                      PRIVATE opencv_core opencv_imgproc semsuper_warnings)
install(TARGETS semsuper_tool EXPORT semsuperTargets ARCHIVE DESTINATION ${CMAKE_INSTALL_LIBDIR})
install(DIRECTORY include/ DESTINATION ${CMAKE_INSTALL_INCLUDEDIR})
