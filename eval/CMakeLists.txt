# ratslam_eval: evaluation of replay output against ground truth, and map plots.
# Owned by the eval author; see docs/evaluation.md.
find_package(OpenCV REQUIRED COMPONENTS core imgproc imgcodecs)
find_package(nlohmann_json 3 REQUIRED)

add_library(ratslam_eval STATIC
  src/io.cpp
  src/metrics.cpp
  src/evaluate.cpp
  src/plot.cpp
  src/cli.cpp)
target_include_directories(ratslam_eval PUBLIC include)
target_include_directories(ratslam_eval SYSTEM PRIVATE ${OpenCV_INCLUDE_DIRS})
target_link_libraries(ratslam_eval
  PUBLIC ${OpenCV_LIBS}
  PRIVATE ratslam_core ratslam_io ratslam_flags nlohmann_json::nlohmann_json)
