# Hot numeric loops as small header-only functors: no TBB, Embree or OctoMap.
add_library(vigil_kernels INTERFACE)
add_library(vigil::kernels ALIAS vigil_kernels)
target_include_directories(vigil_kernels INTERFACE $<BUILD_INTERFACE:${PROJECT_SOURCE_DIR}>)
target_link_libraries(vigil_kernels INTERFACE Eigen3::Eigen)
