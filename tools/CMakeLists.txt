# tools: the `semsuper` command line. Its shared pieces (options, configuration files, the run
# loop, run summaries: semsuper_run) are a library that the Python module (python/) links too.
add_library(semsuper_run STATIC
  semsuper/cli.cpp
  semsuper/config.cpp
  semsuper/tracking.cpp)
target_include_directories(semsuper_run PUBLIC "${CMAKE_CURRENT_SOURCE_DIR}/semsuper")
target_link_libraries(semsuper_run PUBLIC semsuper::tracker semsuper::io semsuper::synth semsuper::eval
                      PRIVATE CLI11::CLI11 semsuper_warnings)

add_executable(semsuper
  semsuper/main.cpp
  semsuper/cmd_info.cpp
  semsuper/cmd_demo.cpp
  semsuper/cmd_synth.cpp
  semsuper/cmd_data.cpp
  semsuper/cmd_track.cpp
  semsuper/cmd_depth.cpp
  semsuper/render_output.cpp
  semsuper/cmd_render.cpp
  semsuper/cmd_eval.cpp
  semsuper/tool_tracking.cpp
  semsuper/cmd_tools.cpp)
# ROS 1 (SEMSUPER_ROS): bags as input; without it a bag is refused in one line.
if(SEMSUPER_WITH_ROS)
  target_sources(semsuper PRIVATE semsuper/bag_input.cpp semsuper/cmd_ros.cpp)
  target_link_libraries(semsuper PRIVATE semsuper::rosio)
  target_compile_definitions(semsuper PRIVATE SEMSUPER_WITH_ROS=1)
else()
  target_sources(semsuper PRIVATE semsuper/bag_input_none.cpp)
endif()
target_compile_definitions(semsuper PRIVATE SEMSUPER_VERSION="${PROJECT_VERSION}")
target_link_libraries(semsuper PRIVATE semsuper_run semsuper::tracker semsuper::io semsuper::tool semsuper::synth semsuper::stereo semsuper::eval semsuper::shaders
                      opencv_core opencv_imgproc opencv_videoio CLI11::CLI11
                      $<BUILD_INTERFACE:nlohmann_json::nlohmann_json> semsuper_warnings)
install(TARGETS semsuper EXPORT semsuperTargets RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})
