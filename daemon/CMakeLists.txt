# ratslamd, the on-robot daemon. The host build also replays recordings and
# the simulator (ratslam_drivers_host, with OpenCV); the robot's cross build
# (RATSLAM_BUILD_TOOLS=OFF) reads a camera only and needs no OpenCV.
find_package(tomlplusplus REQUIRED)

if(NOT TARGET ratslam_net)
  message(FATAL_ERROR "ratslamd needs net/ (RATSLAM_BUILD_NET=ON, libsodium-dev and libzstd-dev)")
endif()

add_library(ratslamd_lib STATIC daemon_config.cpp fleet_link.cpp frame_loop.cpp notify.cpp snapshots.cpp)
target_include_directories(ratslamd_lib PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(ratslamd_lib
  PUBLIC ratslam_core ratslam_io_config ratslam_drivers ratslam_net
  PRIVATE ratslam_flags tomlplusplus::tomlplusplus)

add_executable(ratslamd ratslamd.cpp)
target_link_libraries(ratslamd PRIVATE ratslamd_lib ratslam_flags)
if(TARGET ratslam_drivers_host)
  target_link_libraries(ratslamd PRIVATE ratslam_drivers_host)
  target_compile_definitions(ratslamd PRIVATE RATSLAMD_HOST_SOURCES)
endif()

# Installation and the Debian package (`cpack -G DEB` in the build directory):
# the daemon, its unit, udev rules, system user and example configuration.
include(GNUInstallDirs)
install(TARGETS ratslamd RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})
install(FILES ${PROJECT_SOURCE_DIR}/systemd/ratslamd.service DESTINATION lib/systemd/system)
install(FILES ${PROJECT_SOURCE_DIR}/systemd/60-ratslamd.rules DESTINATION lib/udev/rules.d)
install(FILES ${PROJECT_SOURCE_DIR}/systemd/ratslamd.sysusers DESTINATION lib/sysusers.d RENAME ratslamd.conf)
install(FILES ${PROJECT_SOURCE_DIR}/systemd/ratslamd.toml DESTINATION ${CMAKE_INSTALL_DOCDIR}/examples)
