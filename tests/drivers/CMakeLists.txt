ratslam_add_test(drivers_tests
  test_can_encoders.cpp
  test_compass.cpp
  test_encoders.cpp
  test_recorder.cpp
  test_v4l2_camera.cpp
  test_wheel_odometry.cpp)
target_link_libraries(drivers_tests PRIVATE ratslam_drivers)
if(TURBOJPEG_LIBRARY)
  target_link_libraries(drivers_tests PRIVATE ${TURBOJPEG_LIBRARY})
endif()
if(RATSLAM_BUILD_TOOLS)
  # Playback of datasets and the simulator: host only.
  target_sources(drivers_tests PRIVATE test_playback.cpp)
  target_link_libraries(drivers_tests PRIVATE ratslam_drivers_host ratslam_sim)
endif()

# Replaces the global allocator to count allocations: its own executable.
ratslam_add_test(drivers_alloc_tests test_no_allocation.cpp)
target_link_libraries(drivers_alloc_tests PRIVATE ratslam_drivers)

if(RATSLAM_LIBCAMERA)
  ratslam_add_test(drivers_libcamera_tests test_libcamera.cpp)
  target_link_libraries(drivers_libcamera_tests PRIVATE ratslam_drivers)
endif()
