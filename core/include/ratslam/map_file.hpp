// Map files: a robot's whole state in one versioned, checksummed byte string.
//
// Layout (all integers and floats little-endian, floats as IEEE-754 bits):
//   magic "RATSLAM\x1a" | u32 version | u32 flags (0) | u64 payload size |
//   payload | u32 CRC-32 (IEEE 802.3) of everything before it.
// The payload holds the structural parameters, the templates (V) with their
// pose-cell links (B), the experience map (G), and the robot's own state:
// pose cells (P), dead reckoning, view-cell activity and visual odometry.
// Encoding and decoding are pure (bytes in, bytes out); files are the
// caller's business.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include "ratslam/engine.hpp"
#include "ratslam/fleet.hpp"

namespace ratslam {

// The version written. Version 3 added the robot's pending switch
// (exp_settle_frames), version 4 the fleet state (FleetState: which peers a
// fleet robot merged, and how), version 5 the pose cells' size in metres
// (pc_cell_x_size) in the header, the last key of the shared structure's
// geometry (structure_keys) it lacked, version 6 each fleet merge's closing
// joins (FleetMerge::closing_joins), version 7 each template's compass
// heading (TemplateStore::Info::compass), version 8 whether a fleet merge
// was found at rest in the peer's map (FleetMerge::at_rest), version 9 visual
// odometry's compass heading (CompassHeading), version 10 a waiting switch's
// frames since its best match (exp_settle_patience_frames), version 11 the
// count of doubtful switches dropped (exp_doubtful_match); version 2 to 10
// files still load, so a robot's saved map survives the upgrade (without what
// they lack).
inline constexpr std::uint32_t kMapFormatVersion = 11;
inline constexpr std::uint32_t kOldestMapFormatVersion = 2;

// What a map file says about itself, readable without a Robot.
struct MapInfo {
    std::uint32_t version = 0;
    std::uint16_t robot = 0;
    int image_width = 0, image_height = 0;
    int template_x_size = 0, template_y_size = 0;
    int pc_dim_xy = 0, pc_dim_th = 0;
    int vt_panoramic = 0;
    std::uint32_t templates = 0, experiences = 0, links = 0;
    std::uint64_t frames = 0;
    double pc_cell_x_size = 0.0;  // 0 in files before version 5, which do not record it
};

// `fleet`: the robot's fleet state (FleetMember::saved_state), or none.
std::vector<std::uint8_t> encode_map(const Robot& robot, int image_width, int image_height,
                                     const FleetState* fleet = nullptr);

// Checks the envelope (magic, version, size, checksum) and reads the header.
bool read_map_info(const std::uint8_t* data, std::size_t size, MapInfo& info, std::string& error);

// Replaces the robot's state and its shared map with the file's. The robot
// must have been built with the same structural parameters and image size,
// and capacities at least the file's counts; otherwise nothing is changed
// and the error says which. With `fleet`, the file's fleet state goes there
// (empty when the file has none); FleetMember::restore_state takes it.
bool decode_map(const std::uint8_t* data, std::size_t size, Robot& robot, int image_width, int image_height,
                std::string& error, FleetState* fleet = nullptr);

std::uint32_t crc32(const std::uint8_t* data, std::size_t size);

}  // namespace ratslam
