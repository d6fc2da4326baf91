# The optional ROS 1 bag reader: Debian's librosbag-storage-dev with the
# sensor_msgs and nav_msgs message headers.
#
# RATSLAM_WITH_ROSBAG = AUTO (use it when found), ON (fail when not found) or
# OFF (never). Defines the INTERFACE target ratslam_rosbag_deps and sets
# RATSLAM_HAVE_ROSBAG when the packages are found.
#
# Not rosbag_storage's own CMake package: it is catkin-generated and drags in
# pluginlib's ament (ROS 2) CMake. The headers and libraries are found directly.

set(RATSLAM_WITH_ROSBAG "AUTO" CACHE STRING "ROS 1 bag support: AUTO, ON or OFF")
set_property(CACHE RATSLAM_WITH_ROSBAG PROPERTY STRINGS AUTO ON OFF)
set(RATSLAM_HAVE_ROSBAG OFF)

if(NOT RATSLAM_WITH_ROSBAG STREQUAL "OFF")
  set(_rosbag_missing "")
  # Headers: rosbag's own, the message headers, and the ones bag.h pulls in
  # through pluginlib (Debian installs those one directory deeper).
  set(_rosbag_headers
    rosbag/bag.h rosbag/view.h sensor_msgs/Image.h sensor_msgs/CompressedImage.h
    nav_msgs/Odometry.h ros/time.h ros/serialization.h)
  set(_rosbag_nested_headers
    pluginlib/class_loader.hpp class_loader/class_loader.hpp rcutils/allocator.h
    rcpputils/shared_library.hpp ament_index_cpp/get_package_prefix.hpp)
  set(_rosbag_include_dirs "")
  foreach(h IN LISTS _rosbag_headers)
    string(MAKE_C_IDENTIFIER "${h}" _id)
    find_path(RATSLAM_ROSBAG_INC_${_id} ${h})
    if(NOT RATSLAM_ROSBAG_INC_${_id})
      list(APPEND _rosbag_missing "${h}")
    endif()
  endforeach()
  foreach(h IN LISTS _rosbag_nested_headers)
    string(MAKE_C_IDENTIFIER "${h}" _id)
    get_filename_component(_dir "${h}" DIRECTORY)
    find_path(RATSLAM_ROSBAG_NESTED_${_id} ${h} PATH_SUFFIXES ${_dir})
    if(RATSLAM_ROSBAG_NESTED_${_id})
      list(APPEND _rosbag_include_dirs "${RATSLAM_ROSBAG_NESTED_${_id}}")
    else()
      list(APPEND _rosbag_missing "${h}")
    endif()
  endforeach()
  set(_rosbag_libs "")
  foreach(l rosbag_storage roscpp_serialization rostime cpp_common console_bridge boost_filesystem)
    find_library(RATSLAM_ROSBAG_LIB_${l} ${l})
    if(RATSLAM_ROSBAG_LIB_${l})
      list(APPEND _rosbag_libs "${RATSLAM_ROSBAG_LIB_${l}}")
    else()
      list(APPEND _rosbag_missing "lib${l}")
    endif()
  endforeach()

  if(_rosbag_missing STREQUAL "")
    set(RATSLAM_HAVE_ROSBAG ON)
    add_library(ratslam_rosbag_deps INTERFACE)
    list(REMOVE_DUPLICATES _rosbag_include_dirs)
    target_include_directories(ratslam_rosbag_deps SYSTEM INTERFACE ${_rosbag_include_dirs})
    target_link_libraries(ratslam_rosbag_deps INTERFACE ${_rosbag_libs})
    message(STATUS "ROS bag support: ON (librosbag_storage, sensor_msgs, nav_msgs found): "
                   "ratslam replay/convert read and write .bag files")
  elseif(RATSLAM_WITH_ROSBAG STREQUAL "ON")
    message(FATAL_ERROR "RATSLAM_WITH_ROSBAG=ON but these are missing: ${_rosbag_missing} "
                        "(scripts/install-deps.sh installs them)")
  else()
    message(STATUS "ROS bag support: OFF (not found: ${_rosbag_missing}); "
                   "ratslam replay/convert will refuse .bag files")
  endif()
else()
  message(STATUS "ROS bag support: OFF (RATSLAM_WITH_ROSBAG=OFF)")
endif()
