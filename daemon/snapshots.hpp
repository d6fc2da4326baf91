// The daemon's snapshots: map files "map-NNNNNN.rsm" in the state directory,
// NNNNNN = the frames the map has seen (so the newest is the highest number).
// Written atomically (temporary file, fsync, rename, fsync of the directory);
// a file that fails its envelope check (magic, size, CRC) is renamed aside to
// "NAME.corrupt", never loaded and never deleted.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include "ratslam/engine.hpp"
#include "ratslam/fleet.hpp"

namespace ratslam::daemon {

// "map-000042.rsm" for 42 frames (more digits past 999999).
std::string snapshot_name(std::uint64_t frames);
// The frame count in a snapshot's name; false if `name` is not one.
bool parse_snapshot_name(const std::string& name, std::uint64_t& frames);
// The snapshots' names in `dir`, newest first.
std::vector<std::string> list_snapshots(const std::string& dir);

// Removes the temporary files of snapshot writes that a crash interrupted
// (".map-NNNNNN.rsm.tmp.*"; never complete, never renamed into place).
// Returns how many.
int remove_interrupted_writes(const std::string& dir);

enum class LoadResult { kLoaded, kNone, kFailed };

struct Loaded {
    std::string name;                      // the snapshot restored
    std::uint64_t frames = 0;
    std::vector<std::string> set_aside;    // corrupt ones renamed to NAME.corrupt
};

// Restores `robot` from the newest snapshot that passes its envelope check;
// corrupt ones are renamed aside on the way. kFailed (with `error`) when a
// sound file does not fit the robot (other parameters or image size): that is
// a configuration mistake, not corruption, so the file is left alone. The
// snapshot's fleet state goes to `fleet` (empty when it has none).
LoadResult load_newest(const std::string& dir, Robot& robot, int width, int height, Loaded& loaded,
                       FleetState& fleet, std::string& error);

// Writes the robot's map, with its fleet state, as the snapshot of its frame
// count and removes all but the newest `keep` snapshots. Returns the name
// written.
bool write_snapshot(const std::string& dir, const Robot& robot, const FleetState& fleet, int width, int height,
                    int keep, std::string& name, std::string& error);

}  // namespace ratslam::daemon
