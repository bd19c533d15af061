# The Cartesian NMPC (eqs. 3-23) as data with exact derivatives; the Ipopt
# adapter and the baselines follow.
add_library(vigil_control
  nmpc_problem.cc
)
add_library(vigil::control ALIAS vigil_control)
target_include_directories(vigil_control PUBLIC $<BUILD_INTERFACE:${PROJECT_SOURCE_DIR}>)
target_link_libraries(vigil_control PUBLIC vigil::robot Eigen3::Eigen)
