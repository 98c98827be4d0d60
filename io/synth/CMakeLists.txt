# synth: the synthetic deforming-tissue generator with its own CPU renderer (independent of the
# tracker's shaders). Writes the native dataset layout through io.
add_library(semsuper_synth STATIC src/synth.cpp src/frame_source.cpp)
add_library(semsuper::synth ALIAS semsuper_synth)
set_target_properties(semsuper_synth PROPERTIES EXPORT_NAME synth)
target_include_directories(semsuper_synth PUBLIC
  "$<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include>" "$<INSTALL_INTERFACE:${CMAKE_INSTALL_INCLUDEDIR}>")
target_link_libraries(semsuper_synth PUBLIC semsuper::io PRIVATE semsuper::kinematics Eigen3::Eigen glm::glm semsuper_warnings)
install(TARGETS semsuper_synth EXPORT semsuperTargets ARCHIVE DESTINATION ${CMAKE_INSTALL_LIBDIR})
install(DIRECTORY include/ DESTINATION ${CMAKE_INSTALL_INCLUDEDIR})
