# The safety layer: the command guard (per-joint limits) and the shield that
# verifies every command's failsafe stop against the obstacle arrival-time
# field. No optimiser inside; it depends on the robot model and the
# monitoring's obstacle spheres only.
add_library(vigil_safety
  command_guard.cc
  shield.cc
)
add_library(vigil::safety ALIAS vigil_safety)
target_include_directories(vigil_safety PUBLIC $<BUILD_INTERFACE:${PROJECT_SOURCE_DIR}>)
target_link_libraries(vigil_safety PUBLIC vigil::robot vigil::fusion Eigen3::Eigen)
