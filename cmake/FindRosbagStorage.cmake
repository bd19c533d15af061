# Finds Debian's ROS 1 bag reader (librosbag-storage-dev and friends) without
# ROS. Their own CMake config needs Python's ament_package, so this module
# uses the headers and libraries directly (see ../shared/BUILD-NOTES.md).
# Defines the imported target RosbagStorage::RosbagStorage.

find_path(RosbagStorage_INCLUDE_DIR rosbag/bag.h)
find_path(RosbagStorage_SENSOR_MSGS_INCLUDE_DIR sensor_msgs/LaserScan.h)
find_path(RosbagStorage_TF2_MSGS_INCLUDE_DIR tf2_msgs/TFMessage.h)
set(_vigil_rosbag_libs rosbag_storage roscpp_serialization rostime cpp_common console_bridge
    boost_system class_loader roslz4)
set(RosbagStorage_LIBRARIES)
foreach(lib ${_vigil_rosbag_libs})
  find_library(RosbagStorage_${lib}_LIBRARY ${lib})
  list(APPEND RosbagStorage_LIBRARIES ${RosbagStorage_${lib}_LIBRARY})
  list(APPEND _vigil_rosbag_required RosbagStorage_${lib}_LIBRARY)
endforeach()

include(FindPackageHandleStandardArgs)
find_package_handle_standard_args(RosbagStorage
  REQUIRED_VARS RosbagStorage_INCLUDE_DIR RosbagStorage_SENSOR_MSGS_INCLUDE_DIR
                RosbagStorage_TF2_MSGS_INCLUDE_DIR ${_vigil_rosbag_required})

if(RosbagStorage_FOUND AND NOT TARGET RosbagStorage::RosbagStorage)
  add_library(RosbagStorage::RosbagStorage INTERFACE IMPORTED)
  set_target_properties(RosbagStorage::RosbagStorage PROPERTIES
    INTERFACE_INCLUDE_DIRECTORIES
      "${RosbagStorage_INCLUDE_DIR};/usr/include/pluginlib;/usr/include/class_loader;/usr/include/rcpputils;/usr/include/rcutils;/usr/include/ament_index_cpp"
    INTERFACE_LINK_LIBRARIES "${RosbagStorage_LIBRARIES}")
endif()
