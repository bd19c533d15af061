# Sensors, simulated sensors, the robot self-filter and recorded-data readers.

# ROS 1's message headers do not compile as C++20: the bag reader alone is
# C++17, in an object library of its own.
add_library(vigil_perception_rosbag OBJECT rosbag_reader.cc)
set_target_properties(vigil_perception_rosbag PROPERTIES CXX_STANDARD 17)
target_include_directories(vigil_perception_rosbag PRIVATE ${PROJECT_SOURCE_DIR})
target_link_libraries(vigil_perception_rosbag PRIVATE vigil::robot Eigen3::Eigen yaml-cpp
  RosbagStorage::RosbagStorage)

add_library(vigil_perception
  bag_records.cc
  folder_reader.cc
  frame_sync.cc
  pcd_reader.cc
  ray_tiles.cc
  recording.cc
  joint_track.cc
  label_io.cc
  self_filter.cc
  sensor.cc
  sensor_yaml.cc
  simulator.cc
  world.cc
  $<TARGET_OBJECTS:vigil_perception_rosbag>
)
add_library(vigil::perception ALIAS vigil_perception)
target_include_directories(vigil_perception PUBLIC $<BUILD_INTERFACE:${PROJECT_SOURCE_DIR}>)
target_link_libraries(vigil_perception
  PUBLIC vigil::robot vigil::raycast vigil::kernels Eigen3::Eigen
  PRIVATE TBB::tbb yaml-cpp opencv_core opencv_imgcodecs opencv_imgproc PNG::PNG TIFF::TIFF BZip2::BZip2 ${PCL_IO_LIBRARIES} ${PCL_COMMON_LIBRARIES}
          RosbagStorage::RosbagStorage)
target_include_directories(vigil_perception PRIVATE ${PCL_INCLUDE_DIRS})
