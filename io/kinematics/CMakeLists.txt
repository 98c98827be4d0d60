# kinematics: the surgical tool as data. The tool model (a kinematic tree in tool.yaml /
# tool.json) and its forward kinematics, a recording's kinematics/ folder (joint readings,
# hand-eye) and tools.json. The method's tool half (the particle filter, the tool surface, the
# per-frame stage) is tracker/tool; this part is in io/ because the synthetic generator
# (io/synth) poses its grasper with the same chain. Never touches engine/.
add_library(semsuper_kinematics STATIC src/tool_model.cpp src/kinematics.cpp)
add_library(semsuper::kinematics ALIAS semsuper_kinematics)
set_target_properties(semsuper_kinematics PROPERTIES EXPORT_NAME kinematics)
target_include_directories(semsuper_kinematics PUBLIC
  "$<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include>" "$<INSTALL_INTERFACE:${CMAKE_INSTALL_INCLUDEDIR}>")
target_link_libraries(semsuper_kinematics PUBLIC semsuper::io Eigen3::Eigen
                      PRIVATE yaml-cpp $<BUILD_INTERFACE:nlohmann_json::nlohmann_json>
                              semsuper_warnings)
install(TARGETS semsuper_kinematics EXPORT semsuperTargets ARCHIVE DESTINATION ${CMAKE_INSTALL_LIBDIR})
install(DIRECTORY include/ DESTINATION ${CMAKE_INSTALL_INCLUDEDIR})
