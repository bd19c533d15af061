add_library(vigil_robot
  checks.cc
  errors.cc
  kinematics.cc
  mesh_loader.cc
  model.cc
  reference_kinematics.cc
  robot_init.cc
  robot_yaml.cc
  sphere_fit.cc
  yaml_reader.cc
  urdf_loader.cc
)
add_library(vigil::robot ALIAS vigil_robot)
target_include_directories(vigil_robot PUBLIC
  $<BUILD_INTERFACE:${PROJECT_SOURCE_DIR}>)
# Eigen is in the public headers; the file formats are not.
target_link_libraries(vigil_robot
  PUBLIC Eigen3::Eigen
  PRIVATE urdfdom::urdfdom_model console_bridge::console_bridge ${TINYXML_LIBRARY}
          assimp::assimp yaml-cpp)
target_include_directories(vigil_robot PRIVATE ${TINYXML_INCLUDE_DIR})
