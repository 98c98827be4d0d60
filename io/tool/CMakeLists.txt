# tool: the surgical tool's half of the framework, on the host. The tool model (a kinematic tree
# in tool.yaml / tool.json) and forward kinematics, the kinematics files of a recording and
# tools.json, and the particle filter that corrects the kinematics against the tool class of
# the segmentation (docs/tools.md). Under io/ because the synthetic generator (io/synth) poses
# its grasper with the same chain; it never touches engine/.
add_library(semsuper_tool STATIC src/tool_model.cpp src/kinematics.cpp src/particle_filter.cpp
            src/tool_surface.cpp)
add_library(semsuper::tool ALIAS semsuper_tool)
set_target_properties(semsuper_tool PROPERTIES EXPORT_NAME tool)
target_include_directories(semsuper_tool PUBLIC
  "$<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include>" "$<INSTALL_INTERFACE:${CMAKE_INSTALL_INCLUDEDIR}>")
target_link_libraries(semsuper_tool PUBLIC semsuper::io Eigen3::Eigen
                      PRIVATE opencv_core opencv_imgproc yaml-cpp
                              $<BUILD_INTERFACE:nlohmann_json::nlohmann_json> semsuper_warnings)
install(TARGETS semsuper_tool EXPORT semsuperTargets ARCHIVE DESTINATION ${CMAKE_INSTALL_LIBDIR})
install(DIRECTORY include/ DESTINATION ${CMAKE_INSTALL_INCLUDEDIR})
