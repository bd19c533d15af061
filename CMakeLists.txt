cmake_minimum_required(VERSION 3.22)
project(vigil VERSION 0.1.0 LANGUAGES C CXX)  # C: PCL's VTK needs it (BUILD-NOTES)

set(CMAKE_CXX_STANDARD 20)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_POSITION_INDEPENDENT_CODE ON)
if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "Build type" FORCE)
endif()
set(CMAKE_RUNTIME_OUTPUT_DIRECTORY ${PROJECT_BINARY_DIR}/bin)
set(CMAKE_LIBRARY_OUTPUT_DIRECTORY ${PROJECT_BINARY_DIR}/lib)
set(CMAKE_ARCHIVE_OUTPUT_DIRECTORY ${PROJECT_BINARY_DIR}/lib)

option(VIGIL_BUILD_TESTS "Build the GoogleTest suite" ON)

# Every dependency is a Debian 12 package; scripts/install-deps installs them.
find_package(Eigen3 3.3 REQUIRED NO_MODULE)
find_package(urdfdom REQUIRED)
find_package(console_bridge REQUIRED)
# TinyXML (urdfdom's XML parser) locates malformed-XML errors by line.
find_path(TINYXML_INCLUDE_DIR tinyxml.h REQUIRED)
find_library(TINYXML_LIBRARY tinyxml REQUIRED)
find_package(assimp REQUIRED)
find_package(yaml-cpp REQUIRED)
find_package(nlohmann_json 3 REQUIRED)
find_package(CLI11 REQUIRED)
find_package(embree 3 REQUIRED)
find_package(TBB REQUIRED)
find_package(OpenCV REQUIRED core imgcodecs imgproc)
find_package(PNG REQUIRED)  # also finds ZLIB
find_package(BZip2 REQUIRED)  # bz2 chunks of a bag read without its index
find_package(TIFF REQUIRED)  # a TIFF frame's size before it is decoded
find_package(PCL REQUIRED COMPONENTS common io)
list(APPEND CMAKE_MODULE_PATH ${PROJECT_SOURCE_DIR}/cmake)
find_package(RosbagStorage REQUIRED)
find_package(octomap REQUIRED)
find_package(PkgConfig REQUIRED)
pkg_check_modules(IPOPT REQUIRED IMPORTED_TARGET ipopt)

add_compile_options(-Wall -Wextra -Wpedantic)

# AddressSanitizer + UndefinedBehaviorSanitizer (scripts/test builds the
# fast unit tests and the bad-input corpus this way, in build-asan/).
option(VIGIL_SANITIZE "Build with AddressSanitizer and UndefinedBehaviorSanitizer" OFF)
if(VIGIL_SANITIZE)
  add_compile_options(-fsanitize=address,undefined -fno-sanitize-recover=undefined -fno-omit-frame-pointer)
  add_link_options(-fsanitize=address,undefined)
endif()

# libFuzzer harnesses (fuzz/; scripts/fuzz builds them in build-fuzz/ with
# clang): every library instrumented for coverage, under ASan and UBSan.
option(VIGIL_FUZZ "Build the libFuzzer harnesses in fuzz/ (needs clang)" OFF)
if(VIGIL_FUZZ)
  add_compile_options(-fsanitize=fuzzer-no-link,address,undefined -fno-omit-frame-pointer)
  add_link_options(-fsanitize=address,undefined)
endif()

# The pipeline, one library per stage (each aliased vigil::<folder>):
#   robot      description, kinematics, sphere model     (everything uses it)
#   raycast    Embree scenes, the instanced robot, packet queries
#   perception sensors, simulated sensors, self-filter, readers
#   kernels    hot loops as header-only functors (voxel grid)
#   fusion     classification, fusion, reachability, obstacle spheres, nearest pairs
#   safety     the command guard and the shield: every command's failsafe verified
#   control    the NMPC (eqs. 3-23), its Ipopt adapter, fallback proposals, baselines
#   pipeline   the public dataflow object and the closed-loop simulation
#   bench      benchmark harness behind `vigil bench`
#   apps       the `vigil` command and its subcommands
add_subdirectory(robot)
add_subdirectory(kernels)
add_subdirectory(raycast)
add_subdirectory(perception)
add_subdirectory(fusion)
add_subdirectory(safety)
add_subdirectory(control)
add_subdirectory(pipeline)
add_subdirectory(bench)
add_subdirectory(apps)

if(VIGIL_BUILD_TESTS)
  enable_testing()
  add_subdirectory(tests)
endif()
if(VIGIL_FUZZ)
  add_subdirectory(fuzz)
endif()

# `cmake --install`: the libraries, their headers under include/vigil, and
# a CMake package for find_package(vigil) (tests/consumer builds against it).
include(CMakePackageConfigHelpers)
set(VIGIL_EXPORTED robot kernels raycast perception fusion safety control pipeline)
foreach(part IN LISTS VIGIL_EXPORTED)
  get_target_property(type vigil_${part} TYPE)
  if(type STREQUAL "INTERFACE_LIBRARY")
    target_include_directories(vigil_${part} INTERFACE $<INSTALL_INTERFACE:include/vigil>)
  else()
    target_include_directories(vigil_${part} PUBLIC $<INSTALL_INTERFACE:include/vigil>)
  endif()
  set_target_properties(vigil_${part} PROPERTIES EXPORT_NAME ${part})
  install(TARGETS vigil_${part} EXPORT vigilTargets ARCHIVE DESTINATION lib LIBRARY DESTINATION lib)
  install(DIRECTORY ${part}/ DESTINATION include/vigil/${part} FILES_MATCHING PATTERN "*.h")
endforeach()
install(EXPORT vigilTargets NAMESPACE vigil:: DESTINATION lib/cmake/vigil)
configure_package_config_file(cmake/vigilConfig.cmake.in ${PROJECT_BINARY_DIR}/vigilConfig.cmake
  INSTALL_DESTINATION lib/cmake/vigil)
write_basic_package_version_file(${PROJECT_BINARY_DIR}/vigilConfigVersion.cmake COMPATIBILITY SameMajorVersion)
install(FILES ${PROJECT_BINARY_DIR}/vigilConfig.cmake ${PROJECT_BINARY_DIR}/vigilConfigVersion.cmake
  cmake/FindRosbagStorage.cmake DESTINATION lib/cmake/vigil)
install(TARGETS vigil RUNTIME DESTINATION bin)
