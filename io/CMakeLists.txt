# io: files (images, later datasets, .npy, camera files, tracks, PLY/CSV/JSON). Never touches engine/.
add_library(semsuper_io STATIC
  src/image_io.cpp
  src/json_writer.cpp
  src/json.cpp
  src/yaml.cpp
  src/npy.cpp
  src/pickle.cpp
  src/camera_file.cpp
  src/tracks.cpp
  src/dataset.cpp
  src/frame_source.cpp
  src/ply.cpp
  src/param_table.cpp
  src/dataset_params.cpp)
add_library(semsuper::io ALIAS semsuper_io)
set_target_properties(semsuper_io PROPERTIES EXPORT_NAME io)
target_include_directories(semsuper_io PUBLIC
  "$<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include>" "$<INSTALL_INTERFACE:${CMAKE_INSTALL_INCLUDEDIR}>")
target_link_libraries(semsuper_io PUBLIC yaml-cpp PRIVATE semsuper::OpenImageIO
                      $<BUILD_INTERFACE:nlohmann_json::nlohmann_json> semsuper_warnings)
target_compile_features(semsuper_io PUBLIC cxx_std_20)

install(TARGETS semsuper_io EXPORT semsuperTargets ARCHIVE DESTINATION ${CMAKE_INSTALL_LIBDIR})
install(DIRECTORY include/ DESTINATION ${CMAKE_INSTALL_INCLUDEDIR})
add_subdirectory(kinematics)
add_subdirectory(synth)
add_subdirectory(eval)
if(SEMSUPER_WITH_ROS)
  add_subdirectory(ros)
endif()
