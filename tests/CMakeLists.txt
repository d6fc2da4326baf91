if(CMAKE_CROSSCOMPILING)
  # Debian's googletest sources, built with the cross compiler.
  set(INSTALL_GTEST OFF CACHE BOOL "" FORCE)
  # (its CMake defines the GTest:: targets itself)
  add_subdirectory(/usr/src/googletest ${CMAKE_BINARY_DIR}/googletest EXCLUDE_FROM_ALL)
else()
  find_package(GTest REQUIRED)
endif()
include(GoogleTest)

# Helper: one GoogleTest executable per area, registered with ctest.
# Tests find the shared data (../shared next to the checkout) through this macro.
get_filename_component(RATSLAM_SHARED_DIR "${PROJECT_SOURCE_DIR}/../shared" ABSOLUTE)
function(ratslam_add_test name)
  add_executable(${name} ${ARGN})
  target_link_libraries(${name} PRIVATE ratslam_flags GTest::gtest GTest::gtest_main GTest::gmock)
  # Helpers shared by the test directories (counting_allocator.hpp).
  target_include_directories(${name} PRIVATE ${PROJECT_SOURCE_DIR}/tests)
  target_compile_definitions(${name} PRIVATE
    RATSLAM_SHARED_DIR="${RATSLAM_SHARED_DIR}"
    RATSLAM_SOURCE_DIR="${PROJECT_SOURCE_DIR}"
    RATSLAM_BINARY_DIR="${PROJECT_BINARY_DIR}")
  gtest_discover_tests(${name} DISCOVERY_TIMEOUT 60 PROPERTIES TIMEOUT 600)
endfunction()

add_subdirectory(core)
add_subdirectory(drivers)
if(RATSLAM_BUILD_NET)
  add_subdirectory(net)
endif()
if(RATSLAM_BUILD_TOOLS)
  add_subdirectory(io)
  add_subdirectory(sim)
  add_subdirectory(eval)
  add_subdirectory(tools)
  if(RATSLAM_BUILD_DAEMON)
    add_subdirectory(daemon)
  endif()
  if(RATSLAM_HAVE_ROSBAG)
    add_subdirectory(rosbag)
  endif()
endif()
