ratslam_add_test(net_tests
  test_wire.cpp
  test_crypto.cpp
  test_reassembly.cpp)
target_link_libraries(net_tests PRIVATE ratslam_net)
