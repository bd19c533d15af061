# The `vigil` subcommands (vigil::apps) and the executable that runs them.
add_library(vigil_apps
  audit_command.cc
  bench_commands.cc
  common.cc
  filter_command.cc
  inspect_command.cc
  monitor_command.cc
  paper_command.cc
  recording_summary.cc
  robot_commands.cc
  sim_command.cc
)
add_library(vigil::apps ALIAS vigil_apps)
target_include_directories(vigil_apps PUBLIC $<BUILD_INTERFACE:${PROJECT_SOURCE_DIR}>)
target_link_libraries(vigil_apps
  PUBLIC CLI11::CLI11 Eigen3::Eigen
  PRIVATE vigil::robot vigil::perception vigil::fusion vigil::bench vigil::pipeline vigil::control nlohmann_json::nlohmann_json)
# The embedded default data, used when a command names no file.
target_compile_definitions(vigil_apps PRIVATE VIGIL_DATA_DIR="${PROJECT_SOURCE_DIR}/data")

add_executable(vigil main.cc)
target_link_libraries(vigil PRIVATE vigil::apps vigil::robot)
target_compile_definitions(vigil PRIVATE VIGIL_VERSION="${PROJECT_VERSION}")
