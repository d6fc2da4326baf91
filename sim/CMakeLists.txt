# ratslam_sim: host-side simulator that generates datasets (frames, odometry,
# ground truth) of robots driving in simulated worlds. Standard library only.
add_library(ratslam_sim STATIC
  src/rng.cpp
  src/world.cpp
  src/camera.cpp
  src/robot.cpp
  src/dataset.cpp
  src/scenarios.cpp
  src/cli.cpp)
target_include_directories(ratslam_sim PUBLIC include)
target_link_libraries(ratslam_sim PRIVATE ratslam_flags)
