# ratslam_drivers: the robot's hardware behind small interfaces (V4L2 camera,
# wheel encoders over GPIO or CAN, I2C compass), odometry, and the dataset
# recorder. Plain Linux C++; libjpeg-turbo (MJPEG) and libgpiod (GPIO
# encoders) are used when found, so a cross build without them still has
# everything else.
add_library(ratslam_drivers STATIC
  src/can_encoders.cpp
  src/compass.cpp
  src/encoders.cpp
  src/odometry.cpp
  src/quadrature.cpp
  src/recorder.cpp
  src/sys.cpp
  src/v4l2_camera.cpp)
target_include_directories(ratslam_drivers PUBLIC include PRIVATE src)
target_link_libraries(ratslam_drivers PRIVATE ratslam_flags)

# find_path/find_library (not pkg-config) so that a cross build looks only in
# its own sysroot and does not pick up the host's libraries.
find_path(TURBOJPEG_INCLUDE_DIR turbojpeg.h)
find_library(TURBOJPEG_LIBRARY turbojpeg)
if(TURBOJPEG_INCLUDE_DIR AND TURBOJPEG_LIBRARY)
  set(RATSLAM_HAVE_TURBOJPEG ON PARENT_SCOPE)
  set(RATSLAM_HAVE_TURBOJPEG ON)
  target_compile_definitions(ratslam_drivers PUBLIC RATSLAM_HAVE_TURBOJPEG)
  target_include_directories(ratslam_drivers SYSTEM PRIVATE ${TURBOJPEG_INCLUDE_DIR})
  target_link_libraries(ratslam_drivers PUBLIC ${TURBOJPEG_LIBRARY})
else()
  message(STATUS "ratslam_drivers: libjpeg-turbo not found, the camera will refuse MJPG")
endif()

find_path(GPIOD_INCLUDE_DIR gpiod.h)
find_library(GPIOD_LIBRARY gpiod)
if(GPIOD_INCLUDE_DIR AND GPIOD_LIBRARY)
  target_sources(ratslam_drivers PRIVATE src/gpiod_edge_source.cpp)
  target_compile_definitions(ratslam_drivers PUBLIC RATSLAM_HAVE_GPIOD)
  target_include_directories(ratslam_drivers SYSTEM PRIVATE ${GPIOD_INCLUDE_DIR})
  target_link_libraries(ratslam_drivers PUBLIC ${GPIOD_LIBRARY})
else()
  message(STATUS "ratslam_drivers: libgpiod not found, no GPIO encoder backend")
endif()

# Host-side playback sources (a recorded dataset, the simulator): they need
# ratslam_io (OpenCV) and ratslam_sim, which the robot's cross build leaves out.
if(RATSLAM_BUILD_TOOLS)
  add_library(ratslam_drivers_host STATIC src/playback.cpp)
  target_include_directories(ratslam_drivers_host PRIVATE src)
  target_link_libraries(ratslam_drivers_host
    PUBLIC ratslam_drivers
    PRIVATE ratslam_flags ratslam_io ratslam_sim)
endif()

# The Raspberry Pi camera through libcamera (Debian: libcamera-dev), off by default.
option(RATSLAM_LIBCAMERA "Build the libcamera camera backend (needs libcamera-dev)" OFF)
if(RATSLAM_LIBCAMERA)
  find_package(PkgConfig REQUIRED)
  pkg_check_modules(LIBCAMERA REQUIRED IMPORTED_TARGET libcamera)
  target_sources(ratslam_drivers PRIVATE src/libcamera_camera.cpp)
  target_compile_definitions(ratslam_drivers PUBLIC RATSLAM_HAVE_LIBCAMERA)
  target_include_directories(ratslam_drivers SYSTEM PRIVATE ${LIBCAMERA_INCLUDE_DIRS})
  target_link_libraries(ratslam_drivers PUBLIC PkgConfig::LIBCAMERA)
endif()
