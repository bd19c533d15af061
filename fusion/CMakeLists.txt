# Monitoring: per-sensor classification, fusion, reachability grid,
# obstacle spheres and nearest pairs.
add_library(vigil_fusion
  fuse.cc
  monitor.cc
  nearest_obstacles.cc
  octree_export.cc
  reachability.cc
  sensor_volume.cc
)
add_library(vigil::fusion ALIAS vigil_fusion)
target_include_directories(vigil_fusion PUBLIC $<BUILD_INTERFACE:${PROJECT_SOURCE_DIR}>)
target_link_libraries(vigil_fusion PUBLIC vigil::robot vigil::raycast vigil::perception vigil::kernels Eigen3::Eigen
  PRIVATE TBB::tbb ${OCTOMAP_LIBRARIES})
target_include_directories(vigil_fusion PRIVATE ${OCTOMAP_INCLUDE_DIRS})
# Vigil never traps on floating-point exceptions: without this GCC keeps
# float selects (min, ?:) as branches, and the per-ray loops of the
# classification do not vectorise. Results are unchanged. (Only there: on
# fuse.cc it measured slower.)
set_source_files_properties(sensor_volume.cc PROPERTIES COMPILE_OPTIONS -fno-trapping-math)
