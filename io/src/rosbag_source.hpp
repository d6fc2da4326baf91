// The ROS 1 bag reader and writer (built only with RATSLAM_WITH_ROSBAG; this
// file and rosbag_source.cpp are compiled as C++17, as the ROS headers need).
#pragma once

#include <memory>
#include <string>

#include "ratslam_io/frame_source.hpp"

namespace ratslam::io {

std::unique_ptr<FrameSource> open_rosbag_source(const std::string& path, const BagTopics& topics,
                                                std::string& error);

}  // namespace ratslam::io
