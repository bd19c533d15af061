# The harness behind `vigil bench <what> --json`; each stage adds its benchmark.
add_library(vigil_bench
  control_bench.cc
  frame_set.cc
  harness.cc
  kinematics_bench.cc
  monitoring_bench.cc
  selffilter_bench.cc
)
add_library(vigil::bench ALIAS vigil_bench)
target_include_directories(vigil_bench PUBLIC
  $<BUILD_INTERFACE:${PROJECT_SOURCE_DIR}>)
target_link_libraries(vigil_bench PUBLIC vigil::robot vigil::perception vigil::control nlohmann_json::nlohmann_json
  PRIVATE vigil::fusion TBB::tbb ${OCTOMAP_LIBRARIES})
target_include_directories(vigil_bench PRIVATE ${OCTOMAP_INCLUDE_DIRS})
