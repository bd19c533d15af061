# The Cartesian NMPC (eqs. 3-23) as data with exact derivatives, and its
# Ipopt adapter (the only file that includes Ipopt).
add_library(vigil_control
  ipopt_solver.cc
  nmpc_problem.cc
)
add_library(vigil::control ALIAS vigil_control)
target_include_directories(vigil_control PUBLIC $<BUILD_INTERFACE:${PROJECT_SOURCE_DIR}>)
target_link_libraries(vigil_control PUBLIC vigil::robot Eigen3::Eigen PRIVATE PkgConfig::IPOPT)
