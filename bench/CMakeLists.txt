# Benchmarks (docs/benchmarks.md).
find_package(benchmark REQUIRED)

# Google Benchmark programs: per-module costs and template-matching scaling.
add_executable(ratslam_bench
  bench_fleet.cpp
  bench_modules.cpp
  bench_matching.cpp
  bench_kernels.cpp)
target_link_libraries(ratslam_bench PRIVATE ratslam_core ratslam_flags benchmark::benchmark_main)

# Instruction count per Engine frame under callgrind (needs valgrind's
# callgrind.h; its macros do nothing outside valgrind).
find_path(RATSLAM_CALLGRIND_INCLUDE valgrind/callgrind.h)
if(RATSLAM_CALLGRIND_INCLUDE)
  add_executable(ratslam_frame_cost frame_cost.cpp)
  target_include_directories(ratslam_frame_cost SYSTEM PRIVATE ${RATSLAM_CALLGRIND_INCLUDE})
  target_link_libraries(ratslam_frame_cost PRIVATE ratslam_core ratslam_flags)
else()
  message(STATUS "valgrind/callgrind.h not found: ratslam_frame_cost not built")
endif()
