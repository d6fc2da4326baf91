# ratslam_io_config: configuration files (TOML, OpenRatSLAM INI), CSV and
# atomic file writing: all the daemon needs on the robot, without OpenCV.
find_package(tomlplusplus REQUIRED)
add_library(ratslam_io_config STATIC
  src/config.cpp
  src/csv.cpp
  src/files.cpp
  src/text_util.cpp)
target_include_directories(ratslam_io_config
  PUBLIC include ${PROJECT_SOURCE_DIR}/core/include
  PRIVATE src)
# toml++ is only used in the sources, never in the public headers.
target_link_libraries(ratslam_io_config PUBLIC ratslam_core PRIVATE ratslam_flags tomlplusplus::tomlplusplus)

if(NOT RATSLAM_BUILD_TOOLS)
  return()
endif()

# ratslam_io: dataset reading and writing (frames, video, ROS bags) on top.
find_package(OpenCV REQUIRED COMPONENTS core imgproc imgcodecs videoio)

add_library(ratslam_io STATIC
  src/dataset.cpp
  src/dataset_writer.cpp
  src/frame_source.cpp
  src/odometry_pairing.cpp)
target_include_directories(ratslam_io
  PUBLIC include ${PROJECT_SOURCE_DIR}/core/include
  PRIVATE src)
target_include_directories(ratslam_io SYSTEM PRIVATE ${OpenCV_INCLUDE_DIRS})
# OpenCV is only used in the sources, never in the public headers.
target_link_libraries(ratslam_io
  PUBLIC ratslam_io_config
  PRIVATE ratslam_flags ${OpenCV_LIBS})

# The optional ROS 1 bag reader/writer (cmake/RatslamRosbag.cmake), in an
# object library of its own because it must be compiled as C++17.
include(${PROJECT_SOURCE_DIR}/cmake/RatslamRosbag.cmake)
if(RATSLAM_HAVE_ROSBAG)
  add_library(ratslam_io_rosbag OBJECT src/rosbag_source.cpp)
  set_target_properties(ratslam_io_rosbag PROPERTIES CXX_STANDARD 17 POSITION_INDEPENDENT_CODE ON)
  target_include_directories(ratslam_io_rosbag PRIVATE include src)
  target_include_directories(ratslam_io_rosbag SYSTEM PRIVATE ${OpenCV_INCLUDE_DIRS})
  target_link_libraries(ratslam_io_rosbag PRIVATE ratslam_flags ratslam_rosbag_deps)
  target_sources(ratslam_io PRIVATE $<TARGET_OBJECTS:ratslam_io_rosbag>)
  target_link_libraries(ratslam_io PRIVATE ratslam_rosbag_deps)
  target_compile_definitions(ratslam_io PUBLIC RATSLAM_HAVE_ROSBAG=1)
endif()
# The tests of the bag reader are built only when it is.
set(RATSLAM_HAVE_ROSBAG ${RATSLAM_HAVE_ROSBAG} PARENT_SCOPE)
