# A program outside Vigil's tree that uses the installed package, as an
# embedding user would (tests/CMakeLists.txt builds and runs it).
cmake_minimum_required(VERSION 3.22)
project(vigil_consumer LANGUAGES C CXX)
set(CMAKE_CXX_STANDARD 20)
find_package(vigil REQUIRED)
add_executable(consumer main.cc)
target_link_libraries(consumer PRIVATE vigil::pipeline)
