# ROS 1 as Debian 12 packages it (scripts/install-deps.sh: libroscpp-dev, librosbag-dev,
# libcv-bridge-dev, libtf2-ros-dev and the message packages): found by headers and libraries,
# since Debian's pkg-config files are incomplete (rosbag_storage.pc needs a pluginlib.pc that no
# package ships) and catkin is not installed. Defines semsuper::ros1 and SEMSUPER_ROS_FOUND.
set(SEMSUPER_ROS_FOUND OFF)
set(_ros_missing "")
foreach(_h ros/ros.h rosbag/bag.h cv_bridge/cv_bridge.h sensor_msgs/Image.h
           sensor_msgs/PointCloud2.h visualization_msgs/MarkerArray.h
           diagnostic_msgs/DiagnosticArray.h tf2_ros/transform_broadcaster.h)
  string(MAKE_C_IDENTIFIER "${_h}" _v)
  find_path(SEMSUPER_ROS_${_v} "${_h}")
  if(NOT SEMSUPER_ROS_${_v})
    list(APPEND _ros_missing "${_h}")
  endif()
endforeach()
# rosbag/bag.h includes Debian's pluginlib (the ROS 2 one), whose headers sit one folder deeper:
# /usr/include/pluginlib/pluginlib/..., likewise class_loader, ament_index_cpp, rcpputils, rcutils.
set(_ros_nested "")
foreach(_n pluginlib class_loader ament_index_cpp rcpputils rcutils)
  find_path(SEMSUPER_ROS_NESTED_${_n} "${_n}" PATH_SUFFIXES "${_n}" NO_CMAKE_FIND_ROOT_PATH)
  if(SEMSUPER_ROS_NESTED_${_n} AND EXISTS "${SEMSUPER_ROS_NESTED_${_n}}/${_n}")
    list(APPEND _ros_nested "${SEMSUPER_ROS_NESTED_${_n}}")
  else()
    list(APPEND _ros_missing "${_n} headers")
  endif()
endforeach()
set(_ros_libs rosbag rosbag_storage roslz4 cv_bridge tf2_ros tf2 roscpp roscpp_serialization
              rosconsole xmlrpcpp rostime cpp_common console_bridge class_loader rcpputils
              rcutils ament_index_cpp tinyxml2)
set(_ros_paths "")
foreach(_l ${_ros_libs})
  find_library(SEMSUPER_ROS_LIB_${_l} NAMES ${_l})
  if(SEMSUPER_ROS_LIB_${_l})
    list(APPEND _ros_paths "${SEMSUPER_ROS_LIB_${_l}}")
  else()
    list(APPEND _ros_missing "lib${_l}")
  endif()
endforeach()
find_package(Boost QUIET COMPONENTS system thread filesystem)
if(NOT Boost_FOUND)
  list(APPEND _ros_missing "Boost (system, thread, filesystem)")
endif()
if(_ros_missing STREQUAL "")
  set(SEMSUPER_ROS_FOUND ON)
  add_library(semsuper_ros1 INTERFACE)
  add_library(semsuper::ros1 ALIAS semsuper_ros1)
  target_include_directories(semsuper_ros1 SYSTEM INTERFACE "${SEMSUPER_ROS_ros_ros_h}" ${_ros_nested})
  target_link_libraries(semsuper_ros1 INTERFACE ${_ros_paths} Boost::system Boost::thread
                        Boost::filesystem)
else()
  string(REPLACE ";" ", " SEMSUPER_ROS_MISSING "${_ros_missing}")
endif()
