// `ratslam sequence`: several recordings (or parts of them) as one dataset, played
// one after another: the thesis's "video sharing" (section 3.3.1), with virtual turns.
#pragma once

#include <cstddef>
#include <functional>
#include <string>
#include <vector>

namespace ratslam::tools {

struct SequenceReport {
    struct Row {
        std::string spec;
        std::size_t frames = 0;
        double recording_s = 0.0;  // 0 for a virtual turn
        bool is_virtual = false;
        bool after_gap = false;    // the motion into its first frame is not known (odometry_gaps.csv)
    };
    std::vector<Row> segments;
    std::size_t frames = 0;
    int width = 0, height = 0;
    double played_s = 0.0;     // video time played into the map
    double recording_s = 0.0;  // time robots spent recording it (thesis Table 1)
};

// Writes the sequence of segments (DATASET or DATASET@FIRST:END) as a dataset
// directory at `out`, atomically. False with `error` naming the problem.
bool write_sequence(std::size_t count, const std::function<std::string(std::size_t)>& spec_of, const std::string& out,
                    SequenceReport& report, std::string& error);

// argv[0] = "sequence".
int sequence_main(int argc, char** argv);

}  // namespace ratslam::tools
