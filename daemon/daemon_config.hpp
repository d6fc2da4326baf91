// The daemon's configuration file: one TOML file with a [daemon] table for the
// daemon itself and the engine's [general]/[ratslam]/[visual_odometry] tables,
// read by ratslam_io's parser exactly as everywhere else.
#pragma once

#include <cstdint>
#include <string>

#include "ratslam_io/config.hpp"

namespace ratslam::daemon {

enum class SourceKind { kDataset, kSim, kCamera };

struct DaemonConfig {
    std::string state_directory;       // required: snapshots live here
    double snapshot_interval_s = 60.0;
    int snapshots_kept = 3;
    std::uint16_t robot_id = 0;
    SourceKind source = SourceKind::kDataset;
    std::string dataset;               // source = "dataset": a dataset directory or video
    std::string scenario = "loop";     // source = "sim"
    std::string run;                   // source = "sim": "A", "B", ... ("" = the first)
    std::uint64_t seed = 1;            // source = "sim"
    double rate = 1.0;                 // playback speed factor, 0 = unpaced
    std::string camera_device = "/dev/video0";  // source = "camera"
    int camera_width = 640, camera_height = 480;
    std::string camera_format = "YUYV";         // "GREY", "YUYV" or "MJPG"
    bool visual_odometry = false;      // ignore recorded odometry (a camera has none here)
    io::Config engine;                 // [general], [ratslam], [visual_odometry]
};

// Reads `path`. On failure returns false with `error` = "FILE:LINE: key 'KEY': problem"
// (or "FILE: problem").
bool load_daemon_config(const std::string& path, DaemonConfig& out, std::string& error);

}  // namespace ratslam::daemon
