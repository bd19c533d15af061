# Sensors, simulated sensors, the robot self-filter and recorded-data readers.
add_library(vigil_perception
  ray_tiles.cc
  self_filter.cc
  sensor.cc
  sensor_yaml.cc
  simulator.cc
  world.cc
)
add_library(vigil::perception ALIAS vigil_perception)
target_include_directories(vigil_perception PUBLIC $<BUILD_INTERFACE:${PROJECT_SOURCE_DIR}>)
target_link_libraries(vigil_perception
  PUBLIC vigil::robot vigil::raycast Eigen3::Eigen
  PRIVATE TBB::tbb yaml-cpp)
