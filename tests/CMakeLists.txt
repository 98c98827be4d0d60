find_package(Catch2 2.13 REQUIRED)
include(Catch)

# Kernel tests write their pipeline cache here, not into $HOME. Every test runs on lavapipe, the
# reference platform, even where a GPU is the default (-DSEMSUPER_TEST_DEVICE= : the default): the
# kernel tests' main sets it, the scripts and pytest get SEMSUPER_DEVICE (catch_discover_tests
# flattens a list of ENVIRONMENT entries, so SEMSUPER_TEST_ENV stays one entry).
set(SEMSUPER_TEST_DEVICE "llvmpipe" CACHE STRING "Vulkan device of the tests (SEMSUPER_DEVICE)")
set(SEMSUPER_TEST_ENV "SEMSUPER_CACHE_DIR=${CMAKE_BINARY_DIR}/test-cache")

# CPU tests: references, shader table, io. Need no Vulkan device.
add_executable(semsuper_unit_tests
  unit/main.cpp
  unit/test_shader_table.cpp
  unit/test_references.cpp
  unit/test_io.cpp
  unit/test_npy_pickle.cpp
  unit/test_tracks_camera_ply.cpp
  unit/test_camera_formats.cpp
  unit/test_dataset.cpp
  unit/test_device_choice.cpp
  unit/test_parser_mutations.cpp
  unit/test_synth.cpp
  unit/test_stereo.cpp
  unit/test_eval.cpp
  unit/test_params.cpp
  unit/test_render_loss_reference.cpp
  unit/test_solver.cpp
  unit/test_linear_solver.cpp
  unit/test_optical_flow.cpp
  unit/test_large_motion_flow.cpp
  unit/test_segmentation_model.cpp
  unit/test_tool.cpp)
target_include_directories(semsuper_unit_tests PRIVATE support)
target_compile_definitions(semsuper_unit_tests PRIVATE SEMSUPER_TEST_DATA_DIR="${CMAKE_CURRENT_SOURCE_DIR}/data"
                           SEMSUPER_TOOL_MODELS_DIR="${PROJECT_SOURCE_DIR}/io/kinematics/models")
target_link_libraries(semsuper_unit_tests PRIVATE semsuper::engine semsuper::tracker semsuper::segmentation semsuper::shaders semsuper::io semsuper::tool semsuper::synth semsuper::stereo semsuper::eval
                      Catch2::Catch2 semsuper_warnings)
# The linear-solver tests build their dense references with Eigen.
target_link_libraries(semsuper_unit_tests PRIVATE Eigen3::Eigen)
catch_discover_tests(semsuper_unit_tests TEST_PREFIX "unit: " PROPERTIES ENVIRONMENT "${SEMSUPER_TEST_ENV}")

# The tool, stereo and dataset parameter tables as the command line's options and the ROS node's
# parameters (tools/semsuper's option library; no device).
add_executable(semsuper_options_tests unit/main.cpp unit/test_param_tables.cpp)
target_link_libraries(semsuper_options_tests PRIVATE semsuper_options Catch2::Catch2 semsuper_warnings)
catch_discover_tests(semsuper_options_tests TEST_PREFIX "unit: " PROPERTIES ENVIRONMENT "${SEMSUPER_TEST_ENV}")

# Kernel tests on the Vulkan device (lavapipe in CI) with validation layers; skipped (77) without
# a device unless CI=true.
add_executable(semsuper_gpu_tests
  support/gpu_test_main.cpp
  gpu/test_engine.cpp
  gpu/test_preprocess.cpp
  gpu/test_partial_sums.cpp
  gpu/test_frame_attributes.cpp
  gpu/test_icp_terms.cpp
  gpu/test_warp_surfels.cpp
  gpu/test_fusion_merge.cpp
  gpu/test_fusion_compact.cpp
  gpu/test_nearest_boundary.cpp
  gpu/test_morph_terms.cpp
  gpu/test_flow_terms.cpp
  gpu/test_splat_renderer.cpp
  gpu/test_point_splat.cpp
  gpu/test_render_loss.cpp
  gpu/test_tracker_end_to_end.cpp
  gpu/test_tracker_exclusion.cpp
  gpu/test_pipeline_run.cpp
  gpu/test_tracker_labels_only.cpp
  gpu/test_semantic_tracking.cpp
  gpu/test_large_motion.cpp)
target_include_directories(semsuper_gpu_tests PRIVATE support)
target_compile_definitions(semsuper_gpu_tests PRIVATE SEMSUPER_TEST_DEVICE="${SEMSUPER_TEST_DEVICE}")
target_link_libraries(semsuper_gpu_tests PRIVATE semsuper::tracker semsuper::pipeline semsuper::synth semsuper::shaders
                      Catch2::Catch2 semsuper_warnings)
catch_discover_tests(semsuper_gpu_tests TEST_PREFIX "gpu: "
  PROPERTIES SKIP_RETURN_CODE 77 ENVIRONMENT "${SEMSUPER_TEST_ENV}")

# Command-line and build-system tests (bash scripts; each says what it checks).
set(SCRIPT_ENV "SEMSUPER=$<TARGET_FILE:semsuper>" "SOURCE_DIR=${PROJECT_SOURCE_DIR}"
    "BINARY_DIR=${CMAKE_BINARY_DIR}" "${SEMSUPER_TEST_ENV}" "SEMSUPER_DEVICE=${SEMSUPER_TEST_DEVICE}")
foreach(script layout_rules cli_no_device cli_info cli_demo cli_data cli_check cli_track cli_track_points cli_reliability cli_full_disk cli_plausibility cli_signals cli_out_folder cli_stereo cli_eval cli_config cli_many cli_bench build_broken_shader install_consumer)
  add_test(NAME "cli: ${script}" COMMAND bash "${CMAKE_CURRENT_SOURCE_DIR}/scripts/${script}.sh")
  set_tests_properties("cli: ${script}" PROPERTIES ENVIRONMENT "${SCRIPT_ENV}" SKIP_RETURN_CODE 77)
endforeach()
set_tests_properties("cli: install_consumer" "cli: build_broken_shader" PROPERTIES TIMEOUT 600)
# Tool tracking from the command line (docs/tools.md).
add_test(NAME "cli: cli_tools" COMMAND bash "${CMAKE_CURRENT_SOURCE_DIR}/scripts/cli_tools.sh")
set_tests_properties("cli: cli_tools" PROPERTIES ENVIRONMENT "${SCRIPT_ENV}" SKIP_RETURN_CODE 77)
# The tool in `semsuper track`: drawn by --render, --tool-mask, --tool-biases.
add_test(NAME "cli: cli_track_tool" COMMAND bash "${CMAKE_CURRENT_SOURCE_DIR}/scripts/cli_track_tool.sh")
set_tests_properties("cli: cli_track_tool" PROPERTIES ENVIRONMENT "${SCRIPT_ENV}" SKIP_RETURN_CODE 77)

# ROS 1 (SEMSUPER_ROS): the time matching and message conversions; bags written from a
# synthetic scene, tracked as the folder is (docs/ros.md).
if(SEMSUPER_WITH_ROS)
  add_executable(semsuper_ros_unit_tests unit/main.cpp ros/test_rosio.cpp)
  target_link_libraries(semsuper_ros_unit_tests PRIVATE semsuper::rosio Catch2::Catch2 semsuper_warnings)
  catch_discover_tests(semsuper_ros_unit_tests TEST_PREFIX "unit: ros: ")
  add_executable(semsuper_write_test_bag ros/write_test_bag.cpp)
  target_link_libraries(semsuper_write_test_bag PRIVATE semsuper::io semsuper::kinematics semsuper_ros1_bridge)
  add_executable(semsuper_record_points ros/record_points.cpp)
  set_target_properties(semsuper_record_points PROPERTIES CXX_STANDARD 17)
  target_link_libraries(semsuper_record_points PRIVATE semsuper::ros1)
  add_test(NAME "cli: cli_ros_live" COMMAND bash "${CMAKE_CURRENT_SOURCE_DIR}/scripts/cli_ros_live.sh")
  set_tests_properties("cli: cli_ros_live" PROPERTIES
    ENVIRONMENT "${SCRIPT_ENV};WRITE_TEST_BAG=$<TARGET_FILE:semsuper_write_test_bag>;RECORD_POINTS=$<TARGET_FILE:semsuper_record_points>"
    SKIP_RETURN_CODE 77 TIMEOUT 900)
  # roslaunch of the node from the build tree's ROS package (build/ros; docs/ros.md).
  add_test(NAME "cli: cli_ros_launch" COMMAND bash "${CMAKE_CURRENT_SOURCE_DIR}/scripts/cli_ros_launch.sh")
  set_tests_properties("cli: cli_ros_launch" PROPERTIES
    ENVIRONMENT "${SCRIPT_ENV};WRITE_TEST_BAG=$<TARGET_FILE:semsuper_write_test_bag>;RECORD_POINTS=$<TARGET_FILE:semsuper_record_points>;SEMSUPER_ROS_PREFIX=${SEMSUPER_ROS_PREFIX}"
    SKIP_RETURN_CODE 77 TIMEOUT 300)
  add_test(NAME "cli: cli_ros_bag" COMMAND bash "${CMAKE_CURRENT_SOURCE_DIR}/scripts/cli_ros_bag.sh")
  set_tests_properties("cli: cli_ros_bag" PROPERTIES
    ENVIRONMENT "${SCRIPT_ENV};WRITE_TEST_BAG=$<TARGET_FILE:semsuper_write_test_bag>"
    SKIP_RETURN_CODE 77 TIMEOUT 1800)
endif()

# The Python module's tests (pytest; python/tests/), with the module from the build tree.
if(SEMSUPER_PYTHON)
  # `cmake --install --component python` into a virtual environment, imported from there.
  add_test(NAME "cli: python_venv" COMMAND bash "${CMAKE_CURRENT_SOURCE_DIR}/scripts/python_venv.sh")
  set_tests_properties("cli: python_venv" PROPERTIES ENVIRONMENT "${SCRIPT_ENV}"
                       SKIP_RETURN_CODE 77 TIMEOUT 300)
  execute_process(COMMAND "${Python3_EXECUTABLE}" -c "import pytest" RESULT_VARIABLE _pytest_rc
                  OUTPUT_QUIET ERROR_QUIET)
  if(_pytest_rc EQUAL 0)
    add_test(NAME "python: pytest"
             COMMAND "${Python3_EXECUTABLE}" -m pytest -q -p no:cacheprovider
                     "${PROJECT_SOURCE_DIR}/python/tests")
    set_tests_properties("python: pytest" PROPERTIES
      ENVIRONMENT "${SCRIPT_ENV};PYTHONPATH=${CMAKE_BINARY_DIR}/python;PYTHONDONTWRITEBYTECODE=1"
      SKIP_RETURN_CODE 77 TIMEOUT 600)
  else()
    message(WARNING "semsuper: pytest not found for ${Python3_EXECUTABLE}: no Python tests "
                    "(scripts/install-deps.sh installs python3-pytest)")
  endif()
endif()
