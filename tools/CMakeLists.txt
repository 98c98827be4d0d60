# tools: the `semsuper` command line, one cmd_*.cpp per command, over the pipeline library
# (tracker/pipeline). What is here is the command line's own: options (cli.cpp, by CLI11; the
# tracker's generated from the parameter table), output folders, renders, the ROS node's loop.
# The options generated from the parameter tables (and the node's ROS parameters) are a library
# of their own, so that the unit tests reach them (tests/unit/test_param_tables.cpp).
add_library(semsuper_options STATIC
  semsuper/cli.cpp
  semsuper/tracker_options.cpp
  semsuper/stereo_options.cpp
  semsuper/tool_tracking.cpp
  semsuper/dataset_options.cpp
  semsuper/node_params.cpp)
target_include_directories(semsuper_options PUBLIC semsuper)
target_link_libraries(semsuper_options PUBLIC semsuper::pipeline semsuper::tracker semsuper::io semsuper::tool semsuper::synth
                      semsuper::stereo PRIVATE CLI11::CLI11 semsuper_warnings)
add_executable(semsuper
  semsuper/main.cpp
  semsuper/segmentation_options.cpp
  semsuper/cmd_info.cpp
  semsuper/cmd_demo.cpp
  semsuper/cmd_synth.cpp
  semsuper/cmd_data.cpp
  semsuper/cmd_track.cpp
  semsuper/cmd_bench.cpp
  semsuper/run_report.cpp
  semsuper/run_folder.cpp
  semsuper/cmd_depth.cpp
  semsuper/render_output.cpp
  semsuper/cmd_render.cpp
  semsuper/cmd_eval.cpp
  semsuper/cmd_segment.cpp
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
# `segment train` runs the Python trainer with the interpreter the build found.
if(NOT DEFINED SEMSUPER_PYTHON_INSTALL_DIR)
  set(SEMSUPER_PYTHON_INSTALL_DIR "lib/python3/dist-packages")
endif()
if(Python3_EXECUTABLE)
  set(_semsuper_python "${Python3_EXECUTABLE}")
else()
  set(_semsuper_python "python3")
endif()
set_source_files_properties(semsuper/cmd_segment.cpp PROPERTIES COMPILE_DEFINITIONS
  "SEMSUPER_PYTHON_EXECUTABLE=\"${_semsuper_python}\";SEMSUPER_PYTHON_INSTALL_DIR=\"${SEMSUPER_PYTHON_INSTALL_DIR}\"")
target_link_libraries(semsuper PRIVATE semsuper_options semsuper::pipeline semsuper::tracker semsuper::io semsuper::tool semsuper::synth semsuper::stereo semsuper::eval semsuper::shaders
                      opencv_core opencv_imgproc opencv_videoio CLI11::CLI11
                      $<BUILD_INTERFACE:nlohmann_json::nlohmann_json> semsuper_warnings)
install(TARGETS semsuper EXPORT semsuperTargets RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})
# The ROS package around the node (package.xml, the launch file, lib/semsuper/; docs/ros.md).
if(SEMSUPER_WITH_ROS)
  include(SemsuperRosPackage)
endif()
