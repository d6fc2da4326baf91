# ratslamd, the on-robot daemon. Built with the host tools: its replay
# sources (dataset, simulator) and its configuration reader need ratslam_io.
find_package(tomlplusplus REQUIRED)

add_library(ratslamd_lib STATIC daemon_config.cpp frame_loop.cpp notify.cpp snapshots.cpp)
target_include_directories(ratslamd_lib PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(ratslamd_lib
  PUBLIC ratslam_core ratslam_io ratslam_drivers
  PRIVATE ratslam_flags tomlplusplus::tomlplusplus)

add_executable(ratslamd ratslamd.cpp)
target_link_libraries(ratslamd PRIVATE ratslamd_lib ratslam_drivers_host ratslam_flags)

# Installation and the Debian package (`cpack -G DEB` in the build directory):
# the daemon, its unit, udev rules, system user and example configuration.
include(GNUInstallDirs)
install(TARGETS ratslamd RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})
install(FILES ${PROJECT_SOURCE_DIR}/systemd/ratslamd.service DESTINATION lib/systemd/system)
install(FILES ${PROJECT_SOURCE_DIR}/systemd/60-ratslamd.rules DESTINATION lib/udev/rules.d)
install(FILES ${PROJECT_SOURCE_DIR}/systemd/ratslamd.sysusers DESTINATION lib/sysusers.d RENAME ratslamd.conf)
install(FILES ${PROJECT_SOURCE_DIR}/systemd/ratslamd.toml DESTINATION ${CMAKE_INSTALL_DOCDIR}/examples)
