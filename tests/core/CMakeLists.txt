ratslam_add_test(core_tests
  test_pose_cells.cpp
  test_local_view.cpp
  test_experience_map.cpp
  test_pose_graph.cpp
  test_id_index.cpp
  test_engine.cpp
  test_merge.cpp
  test_merge_evidence.cpp
  test_map_meetings.cpp
  test_visual_odometry.cpp
  test_sad.cpp
  test_pose_cells_convolution.cpp
  test_bounded_relaxation.cpp
  test_fleet.cpp
  test_match_threads.cpp)
target_link_libraries(core_tests PRIVATE ratslam_core)

# Replaces the global allocator to count allocations: its own executable.
ratslam_add_test(core_alloc_tests test_no_allocation.cpp)
target_link_libraries(core_alloc_tests PRIVATE ratslam_core)
