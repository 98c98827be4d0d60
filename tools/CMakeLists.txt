# tools: the `semsuper` command line.
add_executable(semsuper
  semsuper/main.cpp
  semsuper/cli.cpp
  semsuper/cmd_info.cpp
  semsuper/cmd_demo.cpp
  semsuper/cmd_synth.cpp
  semsuper/cmd_data.cpp
  semsuper/cmd_track.cpp
  semsuper/cmd_depth.cpp
  semsuper/render_output.cpp
  semsuper/cmd_render.cpp
  semsuper/cmd_eval.cpp
  semsuper/config.cpp
  semsuper/tracking.cpp
  semsuper/tool_tracking.cpp
  semsuper/cmd_tools.cpp)
target_compile_definitions(semsuper PRIVATE SEMSUPER_VERSION="${PROJECT_VERSION}")
target_link_libraries(semsuper PRIVATE semsuper::tracker semsuper::io semsuper::tool semsuper::synth semsuper::stereo semsuper::eval semsuper::shaders
                      opencv_core opencv_imgproc opencv_videoio CLI11::CLI11
                      $<BUILD_INTERFACE:nlohmann_json::nlohmann_json> semsuper_warnings)
install(TARGETS semsuper EXPORT semsuperTargets RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})
