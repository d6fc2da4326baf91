# Tests of the ROS 1 bag reader, replay of bags and `ratslam convert`, on bags
# the tests write themselves with rosbag_storage. Built only with bag support,
# as C++17 (the ROS message headers need it).
find_package(nlohmann_json 3 REQUIRED)
find_package(OpenCV REQUIRED COMPONENTS core imgcodecs)

ratslam_add_test(rosbag_tests
  bag_test_util.cpp
  test_bag_reader.cpp
  test_bag_replay.cpp
  test_bag_bad_input.cpp
  test_convert.cpp
  ${CMAKE_CURRENT_SOURCE_DIR}/../tools/tool_test_util.cpp)
set_target_properties(rosbag_tests PROPERTIES CXX_STANDARD 17)
target_include_directories(rosbag_tests PRIVATE ${CMAKE_CURRENT_SOURCE_DIR}/../tools)
target_include_directories(rosbag_tests SYSTEM PRIVATE ${OpenCV_INCLUDE_DIRS})
target_link_libraries(rosbag_tests PRIVATE ratslam_io ratslam_rosbag_deps nlohmann_json::nlohmann_json
  opencv_core opencv_imgcodecs)
target_compile_definitions(rosbag_tests PRIVATE RATSLAM_EXE="$<TARGET_FILE:ratslam>")
add_dependencies(rosbag_tests ratslam)
