# libFuzzer targets for every decoder of net/ (cmake -DRATSLAM_FUZZ=ON with
# clang; see .ci/run and docs/network.md). Run one: ./fuzz_delta -max_total_time=20
set(RATSLAM_FUZZ_TARGETS fuzz_header fuzz_delta fuzz_summary_pull fuzz_node)
foreach(t ${RATSLAM_FUZZ_TARGETS})
  add_executable(${t} ${t}.cpp)
  target_link_libraries(${t} PRIVATE ratslam_net ratslam_flags)
  target_link_options(${t} PRIVATE -fsanitize=fuzzer,address,undefined)
endforeach()
add_custom_target(ratslam_fuzz DEPENDS ${RATSLAM_FUZZ_TARGETS})
