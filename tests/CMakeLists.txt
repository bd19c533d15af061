find_package(GTest REQUIRED)
include(GoogleTest)

# One test binary per folder; test files mirror the source tree.
function(vigil_add_test name)
  cmake_parse_arguments(ARG "" "" "SOURCES;LIBS" ${ARGN})
  add_executable(${name} ${ARG_SOURCES})
  target_include_directories(${name} PRIVATE ${PROJECT_SOURCE_DIR})
  target_link_libraries(${name} PRIVATE ${ARG_LIBS} GTest::gtest_main)
  target_compile_definitions(${name} PRIVATE
    VIGIL_DATA_DIR="${PROJECT_SOURCE_DIR}/data"
    VIGIL_TEST_DIR="${PROJECT_SOURCE_DIR}/tests"
    VIGIL_DEFAULT_ROBOT="${PROJECT_SOURCE_DIR}/data/robots/omni_iiwa14/omni_iiwa14.yaml"
    VIGIL_SANITIZED=$<BOOL:${VIGIL_SANITIZE}>)
  gtest_discover_tests(${name} DISCOVERY_TIMEOUT 60)
endfunction()

vigil_add_test(robot_test
  SOURCES
    robot/default_robot_test.cc
    robot/kinematics_test.cc
    robot/mesh_loader_test.cc
    robot/model_test.cc
    robot/robot_yaml_test.cc
    robot/sphere_fit_test.cc
    robot/urdf_loader_test.cc
  LIBS vigil::robot)

vigil_add_test(raycast_test
  SOURCES
    raycast/robot_scene_test.cc
    raycast/scene_test.cc
  LIBS vigil::raycast)

# Writes ROS 1 bags for the reader tests; C++17 like the reader.
add_library(vigil_test_bag_writer OBJECT perception/bag_writer.cc)
set_target_properties(vigil_test_bag_writer PROPERTIES CXX_STANDARD 17)
target_include_directories(vigil_test_bag_writer PRIVATE ${PROJECT_SOURCE_DIR})
target_link_libraries(vigil_test_bag_writer PRIVATE RosbagStorage::RosbagStorage)

vigil_add_test(perception_test
  SOURCES
    perception/frame_sync_test.cc
    perception/joint_track_test.cc
    perception/recording_test.cc
    perception/self_filter_test.cc
    perception/sensor_test.cc
    perception/simulator_test.cc
    perception/world_test.cc
    $<TARGET_OBJECTS:vigil_test_bag_writer>
  LIBS vigil::perception opencv_core opencv_imgcodecs RosbagStorage::RosbagStorage)

vigil_add_test(kernels_test
  SOURCES
    kernels/distance_transform_test.cc
    kernels/min_pyramid_test.cc
    kernels/voxel_grid_test.cc
    kernels/window_min_test.cc
  LIBS vigil::kernels)

vigil_add_test(fusion_test
  SOURCES
    fusion/fuse_test.cc
    fusion/monitor_test.cc
    fusion/nearest_obstacles_test.cc
    fusion/octree_export_test.cc
    fusion/reachability_test.cc
    fusion/sensor_volume_test.cc
  LIBS vigil::fusion ${OCTOMAP_LIBRARIES} opencv_core opencv_imgcodecs)
target_include_directories(fusion_test PRIVATE ${OCTOMAP_INCLUDE_DIRS})

vigil_add_test(safety_test
  SOURCES
    safety/command_guard_test.cc
    safety/shield_test.cc
  LIBS vigil::safety vigil::fusion)

vigil_add_test(control_test
  SOURCES
    control/capacity_vector_test.cc
    control/controller_test.cc
    control/horizon_qp_test.cc
    control/ipopt_solver_test.cc
    control/nmpc_problem_test.cc
    control/obstacle_selection_test.cc
    control/sqp_solver_test.cc
  LIBS vigil::control)

# Counts allocations by interposing malloc: not with a sanitizer, whose
# runtime interposes it too.
if(NOT VIGIL_SANITIZE)
  vigil_add_test(control_allocation_test
    SOURCES control/allocation_test.cc
    LIBS vigil::control)
endif()

vigil_add_test(pipeline_test
  SOURCES pipeline/audit_test.cc
  LIBS vigil::pipeline vigil::perception vigil::robot)

vigil_add_test(bench_test
  SOURCES bench/harness_test.cc
  LIBS vigil::bench)

vigil_add_test(apps_test
  SOURCES apps/cli_test.cc
  LIBS vigil::robot nlohmann_json::nlohmann_json opencv_imgcodecs opencv_core)
target_compile_definitions(apps_test PRIVATE VIGIL_BINARY="$<TARGET_FILE:vigil>")
add_dependencies(apps_test vigil)

# The bad-input corpus (tests/apps/bad_input_test.cc): the vigil binary on
# hostile files and arguments, each under a memory cap and a time limit.
vigil_add_test(bad_input_test
  SOURCES apps/bad_input_test.cc $<TARGET_OBJECTS:vigil_test_bag_writer>
  LIBS vigil::robot nlohmann_json::nlohmann_json RosbagStorage::RosbagStorage opencv_imgcodecs opencv_core ZLIB::ZLIB)
target_compile_definitions(bad_input_test PRIVATE VIGIL_BINARY="$<TARGET_FILE:vigil>")
add_dependencies(bad_input_test vigil)

# The installed package: install this build into a scratch prefix, build
# tests/consumer against it with find_package(vigil), and run it.
add_test(NAME install_consumer
  COMMAND ${CMAKE_COMMAND} -DBUILD_DIR=${PROJECT_BINARY_DIR} -DSOURCE_DIR=${PROJECT_SOURCE_DIR}
          -DWORK_DIR=${PROJECT_BINARY_DIR}/consumer_test -P ${PROJECT_SOURCE_DIR}/tests/consumer/run.cmake)
set_tests_properties(install_consumer PROPERTIES TIMEOUT 600 RUN_SERIAL TRUE)
