# The Cartesian NMPC (eqs. 3-23) as data with exact derivatives, its Ipopt
# adapter (the only file that includes Ipopt), the controller with its
# real-time guard and fallback proposal, obstacle selection (cases 1-4), and
# the two baselines. Every command they propose goes through safety/.
add_library(vigil_control
  baselines.cc
  controller_config.cc
  horizon_qp.cc
  sqp_solver.cc
  ipopt_solver.cc
  nmpc_controller.cc
  nmpc_problem.cc
  obstacle_selection.cc
  progress.cc
)
add_library(vigil::control ALIAS vigil_control)
target_include_directories(vigil_control PUBLIC $<BUILD_INTERFACE:${PROJECT_SOURCE_DIR}>)
target_link_libraries(vigil_control PUBLIC vigil::robot vigil::fusion vigil::safety Eigen3::Eigen PRIVATE PkgConfig::IPOPT yaml-cpp)
