# rosio: ROS 1 messages and bags as semsuper frames (SEMSUPER_ROS). Used by the `semsuper`
# command (track / check / convert a bag, the live node); nothing else depends on ROS.
#
# ROS 1's generated message headers do not compile as C++20 (std::allocator<void>::rebind is
# gone), so the code that includes ROS headers is a C++17 library of its own (the "bridge",
# bridge/), which hands over plain data (include/semsuper/rosio/bag_file.h) and must not link
# semsuper::io (that would make it C++20).
add_library(semsuper_ros1_bridge STATIC bridge/bag_file.cpp bridge/compressed_depth.cpp
                                        bridge/node_io.cpp)
set_target_properties(semsuper_ros1_bridge PROPERTIES CXX_STANDARD 17 CXX_STANDARD_REQUIRED ON)
target_include_directories(semsuper_ros1_bridge PUBLIC "${CMAKE_CURRENT_SOURCE_DIR}/include")
target_link_libraries(semsuper_ros1_bridge PUBLIC semsuper::ros1 opencv_core PRIVATE opencv_imgcodecs)

add_library(semsuper_rosio STATIC
  src/sync.cpp
  src/messages.cpp
  src/bag.cpp
  src/bag_source.cpp)
add_library(semsuper::rosio ALIAS semsuper_rosio)
target_include_directories(semsuper_rosio PUBLIC "${CMAKE_CURRENT_SOURCE_DIR}/include")
target_link_libraries(semsuper_rosio PUBLIC semsuper::io semsuper::kinematics semsuper_ros1_bridge opencv_core
                      PRIVATE opencv_imgproc opencv_calib3d semsuper_warnings)
