# The public dataflow object: monitoring stages and the controller, wired
# in order and timed (pipeline.h), and the closed-loop simulation behind
# `vigil sim`.
add_library(vigil_pipeline
  audit.cc
  pipeline.cc
  recording_report.cc
  report.cc
  sim.cc
)
add_library(vigil::pipeline ALIAS vigil_pipeline)
target_include_directories(vigil_pipeline PUBLIC $<BUILD_INTERFACE:${PROJECT_SOURCE_DIR}>)
target_link_libraries(vigil_pipeline PUBLIC vigil::fusion vigil::control vigil::perception vigil::raycast
  PRIVATE TBB::tbb yaml-cpp nlohmann_json::nlohmann_json)
