# ratslamd: its configuration and snapshots as units, and the executable run
# as a child process against a stand-in for systemd's notification socket.
ratslam_add_test(daemon_tests
  daemon_harness.cpp
  test_config.cpp
  test_snapshots.cpp
  test_daemon.cpp
  test_frame_loop.cpp
  test_fleet_daemons.cpp)
target_link_libraries(daemon_tests PRIVATE ratslamd_lib ratslam_core ratslam_drivers_host)
# The fleet test compares the daemons' map with `ratslam fleet` of the same recordings.
target_compile_definitions(daemon_tests PRIVATE RATSLAMD_EXE="$<TARGET_FILE:ratslamd>"
  RATSLAM_EXE="$<TARGET_FILE:ratslam>")
add_dependencies(daemon_tests ratslamd ratslam)

# Replaces the global allocator to count allocations in the daemon's frame
# loop: its own executable.
ratslam_add_test(daemon_alloc_tests daemon_harness.cpp test_frame_loop_no_allocation.cpp)
target_link_libraries(daemon_alloc_tests PRIVATE ratslamd_lib ratslam_core ratslam_drivers_host)
target_compile_definitions(daemon_alloc_tests PRIVATE RATSLAMD_EXE="$<TARGET_FILE:ratslamd>")
