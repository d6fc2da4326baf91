// `ratslam plot`: a replay output directory (handled by ratslam_eval) or a map file.
#pragma once

#include <string>

#include "ratslam/params.hpp"
#include "ratslam_eval/types.hpp"

namespace ratslam::tools {

// Reads a map file's experience map (and the robot's final pose) into the
// plotting structure. False with `error` naming the problem.
bool load_map_file_for_plot(const std::string& path, eval::MapData& out, std::string& error);

// Builds parameters able to hold a map file's contents (structure from its
// header, capacities at least its counts). False with `error` on a bad file.
bool params_for_map_file(const std::string& bytes, Params& params, int& width, int& height, std::string& error);

// argv[0] = "plot".
int plot_main(int argc, char** argv);

}  // namespace ratslam::tools
