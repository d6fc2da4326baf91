// The daemon's configuration file: one TOML file with a [daemon] table for the
// daemon itself, [encoders] and [compass] for the robot's odometry, [fleet]
// for sharing with peers, and the
// engine's [general]/[ratslam]/[visual_odometry] tables, read by ratslam_io's
// parser exactly as everywhere else.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include "ratslam_drivers/can_encoders.hpp"
#include "ratslam_drivers/compass.hpp"
#include "ratslam_drivers/gpiod_edge_source.hpp"
#include "ratslam_drivers/odometry.hpp"
#include "ratslam_io/config.hpp"

namespace ratslam::daemon {

enum class SourceKind { kDataset, kSim, kCamera };

enum class EncoderBackend { kNone, kGpiod, kCan };

// [encoders]: the wheel encoders of a differential-drive robot (camera source only).
struct EncodersConfig {
    EncoderBackend backend = EncoderBackend::kNone;
    drivers::WheelGeometry geometry;   // counts_per_revolution, wheel_radius_m, track_width_m, *_reversed
    drivers::GpioEncoderConfig gpio;   // backend = "gpiod": gpio_chip, gpio_lines
    drivers::CanEncoderConfig can;     // backend = "can": can_interface, can_*
};

// [compass]: an I2C magnetometer fused with the wheels' rotation (needs [encoders]).
struct CompassConfig {
    bool enabled = false;              // chip = "none" (default) | "hmc5883l" | "qmc5883l"
    drivers::CompassChip chip = drivers::CompassChip::kHmc5883l;
    std::string i2c_bus = "/dev/i2c-1";
    drivers::HardIronOffsets hard_iron;  // hard_iron_x, hard_iron_y (gauss)
    double fusion_gain_per_s = 0.2;      // HeadingFusion's gain; 0 = the wheels alone
    bool z_down = false;                 // chip mounted upside down
};

// [fleet]: sharing with peer robots over UDP (net/, docs/network.md) and
// merging their maps on the fly (core/fleet.hpp, docs/fleet.md).
struct FleetConfig {
    bool enabled = false;
    std::uint16_t port = 47474;                     // UDP port, bound on every address
    bool multicast = true;                          // discovery on the local link (TTL 1)
    std::string multicast_group = "239.255.74.74";
    std::string multicast_interface = "0.0.0.0";    // its address, or its name (wlan0); 0.0.0.0: the kernel's choice
    std::vector<std::string> peers;                 // static "a.b.c.d:port" (no multicast needed)
    std::string key_file;                           // 32 raw bytes or 64 hex digits; or
    std::string key_credential;                     // a systemd credential ($CREDENTIALS_DIRECTORY/NAME)
    int merge_matches = 5;                          // MergeEvidenceParams::min_matches
    double confirm_m = 5.0;                         // FleetParams::confirm_m
    double confirm_compass_m = 2.0;                 // FleetParams::confirm_compass_m
    double merge_compass_deg = 45.0;                // MergeEvidenceParams::compass_tolerance, degrees
    double confirm_gap_m = 1.0;                     // FleetParams::confirm_gap_m
    int look_back_per_tick = 4;                     // FleetParams::look_back_per_tick
    int evidence_templates_per_frame = 20000;       // FleetParams::evidence_templates_per_frame
    double rate_bytes_per_s = 100000.0;             // send cap (token bucket)
    int max_peers = 8;
};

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
    // odometry = "visual": from the frames. "wheel": a recording's own odometry,
    // or with a camera the [encoders] (and [compass]). Unset: "wheel", except
    // with a camera and no encoders.
    bool visual_odometry = false;
    EncodersConfig encoders;
    CompassConfig compass;
    FleetConfig fleet;
    io::Config engine;                 // [general], [ratslam], [visual_odometry]
};

// Reads `path`. On failure returns false with `error` = "FILE:LINE: key 'KEY': problem"
// (or "FILE: problem").
bool load_daemon_config(const std::string& path, DaemonConfig& out, std::string& error);

}  // namespace ratslam::daemon
