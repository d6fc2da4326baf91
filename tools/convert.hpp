// `ratslam convert`: a ROS 1 bag to a dataset directory and back, so that
// recordings move between this tool and the ROS tools.
#pragma once

namespace ratslam::tools {

// The command line front end (argv[0] = "convert").
int convert_main(int argc, char** argv);

}  // namespace ratslam::tools
