# libFuzzer harnesses (fuzz/README.md), with -DVIGIL_FUZZ=ON and clang:
# every library is built with -fsanitize=fuzzer-no-link,address,undefined
# (the root CMakeLists.txt), the harnesses link libFuzzer's main.
set(_vigil_fuzz_libs vigil::perception vigil::pipeline vigil::control vigil::robot)
function(vigil_add_fuzzer name source)
  add_executable(${name} ${source})
  target_include_directories(${name} PRIVATE ${PROJECT_SOURCE_DIR})
  target_link_libraries(${name} PRIVATE ${_vigil_fuzz_libs})
  target_link_options(${name} PRIVATE -fsanitize=fuzzer)
  target_compile_definitions(${name} PRIVATE
    VIGIL_DEFAULT_ROBOT="${PROJECT_SOURCE_DIR}/data/robots/omni_iiwa14/omni_iiwa14.yaml" ${ARGN})
endfunction()
vigil_add_fuzzer(fuzz_bag fuzz_recording.cc VIGIL_FUZZ_EXTENSION=".bag")
vigil_add_fuzzer(fuzz_pcd fuzz_recording.cc VIGIL_FUZZ_EXTENSION=".pcd")
vigil_add_fuzzer(fuzz_folder fuzz_folder.cc)
vigil_add_fuzzer(fuzz_robot fuzz_robot.cc)
vigil_add_fuzzer(fuzz_config fuzz_config.cc)
