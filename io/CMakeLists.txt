# ratslam_io: configuration files, dataset reading, atomic file writing.
find_package(OpenCV REQUIRED COMPONENTS core imgproc imgcodecs videoio)
find_package(tomlplusplus REQUIRED)

add_library(ratslam_io STATIC
  src/config.cpp
  src/csv.cpp
  src/dataset.cpp
  src/files.cpp
  src/text_util.cpp)
target_include_directories(ratslam_io
  PUBLIC include ${PROJECT_SOURCE_DIR}/core/include
  PRIVATE src)
target_include_directories(ratslam_io SYSTEM PRIVATE ${OpenCV_INCLUDE_DIRS})
# OpenCV and toml++ are only used in the sources, never in the public headers.
target_link_libraries(ratslam_io
  PRIVATE ratslam_flags ${OpenCV_LIBS} tomlplusplus::tomlplusplus)
