# The RatSLAM engine: pure computation, no I/O, no clocks, no allocation per frame.
add_library(ratslam_core STATIC
  src/delta.cpp
  src/engine.cpp
  src/fleet.cpp
  src/experience_map.cpp
  src/id_index.cpp
  src/local_view.cpp
  src/map_meetings.cpp
  src/map_file.cpp
  src/merge.cpp
  src/merge_evidence.cpp
  src/params.cpp
  src/pose_graph.cpp
  src/pose_cells.cpp
  src/visual_odometry.cpp
  src/worker_pool.cpp)
target_include_directories(ratslam_core PUBLIC include)
find_package(Threads REQUIRED)
# Eigen is headers only, the same for every target: a cross build takes the
# build machine's (libeigen3-dev), outside the target's root path.
find_package(Eigen3 3.3 REQUIRED NO_MODULE NO_CMAKE_FIND_ROOT_PATH)
target_link_libraries(ratslam_core PUBLIC Threads::Threads PRIVATE ratslam_flags Eigen3::Eigen)
