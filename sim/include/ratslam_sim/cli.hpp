// `ratslam sim SCENARIO --out DIR [--seed N] [--list]`
#pragma once

namespace ratslam::sim {

// argv[0] is "sim". Returns 0 on success, 2 on bad arguments or an unknown
// scenario, 1 on I/O errors (messages on stderr).
int cli_main(int argc, char** argv);

}  // namespace ratslam::sim
