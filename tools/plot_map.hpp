// `ratslam plot` and `ratslam eval` of a map file (a replay output directory is
// ratslam_eval's business; map files are ours): a robot's map, a merged map,
// or a daemon's snapshot.
#pragma once

#include <cstdint>
#include <string>

#include "ratslam/params.hpp"
#include "ratslam_eval/types.hpp"

namespace ratslam::tools {

// What a map file holds, for plotting and evaluation.
struct MapFileData {
    eval::MapData map;       // experiences, links, and the robot's final pose
    std::uint16_t robot = 0; // whose map it is
    std::uint32_t templates = 0;
};

// Reads a map file's experience map. False with `error` naming the file and
// the problem.
bool load_map_file(const std::string& path, MapFileData& out, std::string& error);

// Builds parameters able to hold a map file's contents (structure from its
// header, capacities at least its counts). False with `error` on a bad file.
bool params_for_map_file(const std::string& bytes, Params& params, int& width, int& height, std::string& error);

// argv[0] = "plot".
int plot_main(int argc, char** argv);
// argv[0] = "eval": ratslam_eval's, able to read map files too.
int eval_main(int argc, char** argv);

}  // namespace ratslam::tools
