# Robot-to-robot sharing over UDP (docs/network.md): the wire codec, the
# AEAD layer, reassembly and the socket-free protocol engine, plus a thin
# UDP socket layer. Needs libsodium and libzstd.
find_package(PkgConfig REQUIRED)
pkg_check_modules(SODIUM REQUIRED IMPORTED_TARGET libsodium)
pkg_check_modules(ZSTD REQUIRED IMPORTED_TARGET libzstd)

add_library(ratslam_net STATIC
  src/wire.cpp
  src/crypto.cpp
  src/reassembly.cpp
  src/node.cpp
  src/udp_socket.cpp)
target_include_directories(ratslam_net PUBLIC include)
target_link_libraries(ratslam_net PUBLIC ratslam_core PkgConfig::SODIUM PkgConfig::ZSTD PRIVATE ratslam_flags)

# Bytes per second per robot at 10 frames/s on a simulated network (docs/network.md).
if(RATSLAM_BUILD_BENCH AND NOT RATSLAM_FUZZ)
  add_executable(ratslam_net_bandwidth bench/net_bandwidth.cpp)
  target_include_directories(ratslam_net_bandwidth PRIVATE testing)
  target_link_libraries(ratslam_net_bandwidth PRIVATE ratslam_net ratslam_flags)
endif()

if(RATSLAM_FUZZ)
  add_subdirectory(fuzz)
endif()
