cmake_minimum_required(VERSION 3.22)
project(ratslam VERSION 0.1.0 LANGUAGES CXX)

set(CMAKE_CXX_STANDARD 20)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)

option(RATSLAM_WERROR "Treat warnings as errors" OFF)
option(RATSLAM_SANITIZE "Build with AddressSanitizer and UBSan" OFF)
option(RATSLAM_BUILD_TOOLS "Build the host tools (needs OpenCV, toml++)" ON)
option(RATSLAM_BUILD_TESTS "Build the tests" ON)
option(RATSLAM_BUILD_BENCH "Build the benchmarks (needs Google Benchmark)" ON)
# Robot-to-robot sharing over UDP (net/, needs libsodium and libzstd for the
# target; off by default when cross-building, where they are not installed).
if(CMAKE_CROSSCOMPILING)
  set(RATSLAM_BUILD_NET_DEFAULT OFF)
else()
  set(RATSLAM_BUILD_NET_DEFAULT ON)
endif()
option(RATSLAM_BUILD_NET "Build net/ (peer-to-peer sharing over UDP)" ${RATSLAM_BUILD_NET_DEFAULT})
# The on-robot daemon (needs net/ and toml++; a cross build for the robot
# turns it on where the target's libraries are installed: rpi3-aarch64).
option(RATSLAM_BUILD_DAEMON "Build ratslamd" ${RATSLAM_BUILD_NET_DEFAULT})

# Compiler flags shared by every target of the project.
add_library(ratslam_flags INTERFACE)
target_compile_options(ratslam_flags INTERFACE
  -Wall -Wextra -Wpedantic -Wshadow -Wnon-virtual-dtor -Woverloaded-virtual
  -Wcast-align -Wimplicit-fallthrough -Wmissing-declarations
  # Determinism: no fused multiply-add contraction, so -O0 and -O3 (and x86 and ARM)
  # round every operation the same way. No -ffast-math anywhere.
  -ffp-contract=off)
if(RATSLAM_WERROR)
  target_compile_options(ratslam_flags INTERFACE -Werror)
endif()
# libFuzzer targets of net/ (clang only): every target is instrumented for
# coverage and AddressSanitizer; build only the fuzz targets (ratslam_fuzz).
option(RATSLAM_FUZZ "Build the libFuzzer targets of net/ (needs clang)" OFF)
if(RATSLAM_FUZZ)
  if(NOT CMAKE_CXX_COMPILER_ID MATCHES "Clang")
    message(FATAL_ERROR "RATSLAM_FUZZ needs clang (-DCMAKE_CXX_COMPILER=clang++)")
  endif()
  target_compile_options(ratslam_flags INTERFACE
    -fsanitize=fuzzer-no-link,address,undefined -fno-sanitize-recover=undefined -fno-omit-frame-pointer -g)
endif()
if(RATSLAM_SANITIZE)
  target_compile_options(ratslam_flags INTERFACE
    -fsanitize=address,undefined -fno-sanitize-recover=all -fno-omit-frame-pointer)
  target_link_options(ratslam_flags INTERFACE -fsanitize=address,undefined)
endif()

add_subdirectory(core)
add_subdirectory(drivers)
if(RATSLAM_BUILD_NET)
  add_subdirectory(net)
endif()
if(RATSLAM_BUILD_TOOLS OR RATSLAM_BUILD_DAEMON)
  add_subdirectory(io)
endif()
if(RATSLAM_BUILD_TOOLS)
  add_subdirectory(sim)
  add_subdirectory(eval)
  add_subdirectory(tools)
endif()
if(RATSLAM_BUILD_DAEMON)
  add_subdirectory(daemon)
endif()
if(RATSLAM_BUILD_TESTS)
  enable_testing()
  add_subdirectory(tests)
endif()
if(RATSLAM_BUILD_BENCH AND RATSLAM_BUILD_TOOLS)
  add_subdirectory(bench)
endif()

# Debian package of the on-robot daemon (cpack -G DEB; see README "Packaging").
set(CPACK_PACKAGE_NAME "ratslamd")
set(CPACK_PACKAGE_CONTACT "RatSLAM fleet maintainers <ratslam@localhost>")
set(CPACK_PACKAGE_DESCRIPTION_SUMMARY "RatSLAM mapping daemon with brain-to-brain map sharing")
set(CPACK_GENERATOR "DEB")
set(CPACK_DEBIAN_PACKAGE_SHLIBDEPS ON)
# A cross build packages for its target (cpack would say the host's).
if(CMAKE_CROSSCOMPILING AND CMAKE_SYSTEM_PROCESSOR STREQUAL "aarch64")
  set(CPACK_DEBIAN_PACKAGE_ARCHITECTURE arm64)
elseif(CMAKE_CROSSCOMPILING AND CMAKE_SYSTEM_PROCESSOR MATCHES "^arm")
  set(CPACK_DEBIAN_PACKAGE_ARCHITECTURE armhf)
endif()
set(CPACK_DEBIAN_PACKAGE_SECTION "science")
set(CPACK_DEBIAN_FILE_NAME DEB-DEFAULT)
set(CPACK_DEBIAN_PACKAGE_CONTROL_EXTRA "${PROJECT_SOURCE_DIR}/systemd/postinst")
set(CPACK_DEBIAN_PACKAGE_CONTROL_STRICT_PERMISSION ON)
include(CPack)
