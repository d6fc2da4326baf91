ratslam_add_test(net_tests
  test_wire.cpp
  test_crypto.cpp
  test_reassembly.cpp
  test_node.cpp
  test_udp.cpp)
target_link_libraries(net_tests PRIVATE ratslam_net)
target_include_directories(net_tests PRIVATE ${PROJECT_SOURCE_DIR}/net/testing)

# Replaces the global allocator to count allocations: its own executable.
ratslam_add_test(net_alloc_tests test_net_no_allocation.cpp)
target_link_libraries(net_alloc_tests PRIVATE ratslam_net)
