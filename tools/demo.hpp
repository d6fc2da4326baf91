// `ratslam demo`: the README's main job, end to end on a built-in scenario.
#pragma once

namespace ratslam::tools {

// argv[0] = "demo".
int demo_main(int argc, char** argv);

}  // namespace ratslam::tools
