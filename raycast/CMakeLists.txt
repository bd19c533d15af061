# Embree 3 behind one RAII layer; no Embree header leaves this folder.
add_library(vigil_raycast
  robot_scene.cc
  scene.cc
)
add_library(vigil::raycast ALIAS vigil_raycast)
target_include_directories(vigil_raycast PUBLIC $<BUILD_INTERFACE:${PROJECT_SOURCE_DIR}>)
target_link_libraries(vigil_raycast PUBLIC vigil::robot Eigen3::Eigen PRIVATE embree)
