find_package(OpenCV REQUIRED COMPONENTS core imgproc imgcodecs videoio)

ratslam_add_test(io_tests
  config_test.cpp
  csv_test.cpp
  dataset_test.cpp
  odometry_pairing_test.cpp
  files_test.cpp)
target_include_directories(io_tests SYSTEM PRIVATE ${OpenCV_INCLUDE_DIRS})
target_link_libraries(io_tests PRIVATE ratslam_io ${OpenCV_LIBS})
target_compile_definitions(io_tests PRIVATE
  RATSLAM_IO_TEST_DATA="${CMAKE_CURRENT_SOURCE_DIR}/data")
