# Integration tests of the `ratslam` host tool: they run the real executable as a
# subprocess (sim -> replay -> eval -> plot, resume, bad input, video datasets).
find_package(nlohmann_json 3 REQUIRED)
find_package(OpenCV REQUIRED COMPONENTS core imgcodecs videoio)

ratslam_add_test(tools_tests
  tool_test_util.cpp
  test_end_to_end.cpp
  test_resume.cpp
  test_bad_input.cpp
  test_outputs.cpp
  test_scenarios.cpp
  test_sequence.cpp
  test_shared_session.cpp
  test_merge_maps.cpp
  test_demo.cpp
  test_settings.cpp
  test_fleet.cpp
  test_calibrate_vo.cpp)
target_include_directories(tools_tests SYSTEM PRIVATE ${OpenCV_INCLUDE_DIRS})
target_link_libraries(tools_tests PRIVATE nlohmann_json::nlohmann_json
  opencv_core opencv_imgcodecs opencv_videoio)
target_compile_definitions(tools_tests PRIVATE RATSLAM_EXE="$<TARGET_FILE:ratslam>")
add_dependencies(tools_tests ratslam)
