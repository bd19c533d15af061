# Monitoring: reachability grid, obstacle spheres and nearest pairs
# (per-sensor classification and fusion follow).
add_library(vigil_fusion
  nearest_obstacles.cc
  reachability.cc
)
add_library(vigil::fusion ALIAS vigil_fusion)
target_include_directories(vigil_fusion PUBLIC $<BUILD_INTERFACE:${PROJECT_SOURCE_DIR}>)
target_link_libraries(vigil_fusion PUBLIC vigil::robot vigil::kernels Eigen3::Eigen PRIVATE TBB::tbb)
