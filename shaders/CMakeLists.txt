# shaders: every *.comp here is one kernel, compiled and embedded at build time
# (cmake/SemsuperShaders.cmake). include/ holds GLSL helpers and kernel_params.h, the
# push-constant structs shared with C++.
file(GLOB SEMSUPER_SHADER_SOURCES CONFIGURE_DEPENDS "${CMAKE_CURRENT_SOURCE_DIR}/*.comp")
list(SORT SEMSUPER_SHADER_SOURCES)
semsuper_add_shader_library(semsuper_shaders
  SOURCES ${SEMSUPER_SHADER_SOURCES}
  INCLUDE_DIR "${CMAKE_CURRENT_SOURCE_DIR}/include"
  HEADER_DIR semsuper/shaders)
add_library(semsuper::shaders ALIAS semsuper_shaders)
set_target_properties(semsuper_shaders PROPERTIES EXPORT_NAME shaders)
# kernel_params.h includes glm: part of the interface.
target_include_directories(semsuper_shaders PUBLIC
  "$<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include>")
target_link_libraries(semsuper_shaders PUBLIC glm::glm)

get_target_property(SEMSUPER_KERNEL_HEADER semsuper_shaders SEMSUPER_GENERATED_HEADER)
install(TARGETS semsuper_shaders EXPORT semsuperTargets ARCHIVE DESTINATION ${CMAKE_INSTALL_LIBDIR})
install(FILES "${SEMSUPER_KERNEL_HEADER}" DESTINATION ${CMAKE_INSTALL_INCLUDEDIR}/semsuper/shaders)
install(FILES include/semsuper/kernel_params.h DESTINATION ${CMAKE_INSTALL_INCLUDEDIR}/semsuper)
