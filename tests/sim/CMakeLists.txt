ratslam_add_test(sim_tests
  test_render.cpp
  test_robot.cpp
  test_dataset.cpp
  test_scenarios.cpp
  test_cli.cpp)
target_link_libraries(sim_tests PRIVATE ratslam_sim)
