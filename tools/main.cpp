// The `ratslam` host tool: one executable, one sub-command per job.
#include <cstdio>
#include <cstring>
#include <string>

#include "calibrate_vo.hpp"
#include "convert.hpp"
#include "demo.hpp"
#include "fleet.hpp"
#include "merge_maps.hpp"
#include "ratslam_eval/cli.hpp"
#include "ratslam_sim/cli.hpp"
#include "plot_map.hpp"
#include "replay.hpp"
#include "sequence.hpp"

namespace {

struct Command {
    const char* name;
    int (*run)(int, char**);
    const char* help;
};

const Command kCommands[] = {
    {"demo", ratslam::tools::demo_main, "simulate a scenario, map it, evaluate and plot (the README's main job)"},
    {"replay", ratslam::tools::replay_main, "run a recorded dataset through the engine"},
    {"merge", ratslam::tools::merge_main, "merge two robots' map files where they share a place (brain-to-brain)"},
    {"fleet", ratslam::tools::fleet_main, "robots mapping at the same time, sharing deltas and merging on the fly"},
    {"calibrate-vo", ratslam::tools::calibrate_vo_main, "fit visual odometry's vtrans_scaling and camera_fov_deg to a recording's wheels"},
    {"convert", ratslam::tools::convert_main, "a ROS 1 bag to a dataset directory, or a dataset to a bag"},
    {"sequence", ratslam::tools::sequence_main, "play several recordings as one dataset (video sharing, virtual turns)"},
    {"sim", ratslam::sim::cli_main, "simulate a scenario into datasets"},
    {"eval", ratslam::tools::eval_main, "measure a map (replay directory or map file) against the ground truth"},
    {"plot", ratslam::tools::plot_main, "draw an experience map, or several on one sheet (replay directory or map file; PNG or SVG)"},
};

void usage(std::FILE* f) {
    std::fputs("usage: ratslam COMMAND [ARGS...]   (ratslam COMMAND --help for its options)\n\ncommands:\n", f);
    for (const Command& c : kCommands) std::fprintf(f, "  %-12s %s\n", c.name, c.help);
}

}  // namespace

int main(int argc, char** argv) {
    if (argc < 2) {
        usage(stderr);
        return 2;
    }
    if (std::strcmp(argv[1], "-h") == 0 || std::strcmp(argv[1], "--help") == 0 || std::strcmp(argv[1], "help") == 0) {
        usage(stdout);
        return 0;
    }
    for (const Command& c : kCommands)
        if (std::strcmp(argv[1], c.name) == 0) return c.run(argc - 1, argv + 1);
    std::fprintf(stderr, "ratslam: unknown command '%s'\n", argv[1]);
    usage(stderr);
    return 2;
}
