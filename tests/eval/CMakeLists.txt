# Tests of ratslam_eval (evaluation metrics, readers, CLI, plots).
find_package(nlohmann_json 3 REQUIRED)
ratslam_add_test(eval_tests
  test_align.cpp
  test_rpe.cpp
  test_closures.cpp
  test_io.cpp
  test_cli.cpp
  test_plot.cpp
  test_shared_data.cpp
  test_experiences.cpp)
target_link_libraries(eval_tests PRIVATE ratslam_eval nlohmann_json::nlohmann_json)
