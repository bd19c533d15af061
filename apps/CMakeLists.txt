add_executable(vigil
  bench_commands.cc
  common.cc
  main.cc
  robot_commands.cc
)
target_include_directories(vigil PRIVATE ${PROJECT_SOURCE_DIR})
target_link_libraries(vigil PRIVATE vigil::robot vigil::bench CLI11::CLI11
  nlohmann_json::nlohmann_json)
# The embedded default robot, used when a command names no robot YAML.
target_compile_definitions(vigil PRIVATE
  VIGIL_VERSION="${PROJECT_VERSION}"
  VIGIL_DEFAULT_ROBOT="${PROJECT_SOURCE_DIR}/data/robots/omni_iiwa14/omni_iiwa14.yaml")
