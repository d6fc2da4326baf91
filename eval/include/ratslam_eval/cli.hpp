// ratslam_eval: command-line entry points, wired into the `ratslam` executable.
//   ratslam eval RESULT --truth DATASET [--json FILE] [--closure-tolerance M] ...
//   ratslam plot RESULT -o map.png|map.svg [--truth DATASET] [--title TEXT] ...
// argv[0] is the sub-command name ("eval" / "plot"). Exit codes: 0 success, 1 bad input
// (missing file, malformed line, unwritable output), 2 bad arguments.
#pragma once

#include <cstdint>
#include <string>

#include "ratslam_eval/types.hpp"

namespace ratslam::eval {

// Reads a map file (a robot's whole state, a format this library does not
// know) into its experience map, whose robot it is and its template count.
// False with `error` naming the file and the problem.
using MapFileReader = bool (*)(const std::string& path, MapData& map, std::int64_t& robot, long long& templates,
                               std::string& error);

int eval_main(int argc, char** argv);
// The same, where RESULT may also be a map file: evaluated on its experiences.
int eval_main_reading_map_files(int argc, char** argv, MapFileReader read_map_file);
int plot_main(int argc, char** argv);
// The same, where each RESULT may also be a map file.
int plot_main_reading_map_files(int argc, char** argv, MapFileReader read_map_file);

}  // namespace ratslam::eval
