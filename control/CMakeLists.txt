# The Cartesian NMPC (eqs. 3-23) as data with exact derivatives, its Ipopt
# adapter (the only file that includes Ipopt), the controller with its
# real-time guard and fallback, obstacle selection (cases 1-4), the command
# guard, and the two baselines.
add_library(vigil_control
  baselines.cc
  command_guard.cc
  controller_config.cc
  ipopt_solver.cc
  nmpc_controller.cc
  nmpc_problem.cc
  obstacle_selection.cc
)
add_library(vigil::control ALIAS vigil_control)
target_include_directories(vigil_control PUBLIC $<BUILD_INTERFACE:${PROJECT_SOURCE_DIR}>)
target_link_libraries(vigil_control PUBLIC vigil::robot vigil::fusion Eigen3::Eigen PRIVATE PkgConfig::IPOPT yaml-cpp)
