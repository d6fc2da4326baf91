// ratslam_eval: command-line entry points, wired into the `ratslam` executable.
//   ratslam eval RESULT --truth DATASET [--json FILE] [--closure-tolerance M] ...
//   ratslam plot RESULT -o map.png|map.svg [--truth DATASET] [--title TEXT] ...
// argv[0] is the sub-command name ("eval" / "plot"). Exit codes: 0 success, 1 bad input
// (missing file, malformed line, unwritable output), 2 bad arguments.
#pragma once

namespace ratslam::eval {

int eval_main(int argc, char** argv);
int plot_main(int argc, char** argv);

}  // namespace ratslam::eval
