// The brain-to-brain demo's figures: one run's (demo.json) and a comparison of
// several seeds (`ratslam demo --seeds`, seeds.json), each measured against
// the two tests of a merge: the merged map within 10% of the single
// robot that drives the whole route, and robot A's part closer to the ground
// truth than in A's own map (B's experiences corrected it).
#pragma once

#include <cstddef>
#include <cstdio>
#include <string>
#include <vector>

namespace ratslam::tools {

// A merged map may be this much worse than the single robot's and still count
// as as good (RMSE over the experiences).
inline constexpr double kWithinSingle = 0.10;

// One way of sharing the maps (sequential session, offline merge, fleet).
struct ModeFigures {
    bool merged = false;
    std::size_t experiences = 0;
    double rmse = 0.0;    // m, the whole merged map, one SE(2) alignment
    double a_part = 0.0;  // m, robot A's experiences aligned alone
    double b_part = 0.0;  // m, robot B's
};

struct DemoFigures {
    std::string scenario;
    unsigned long long seed = 0;
    // What the maps were made with: the simulated robots' wheels ("shared" or
    // "own", ratslam sim --wheels) and the --set KEY=VALUE settings.
    std::string wheels = "shared";
    std::vector<std::string> settings;
    std::size_t single_experiences = 0;
    double single = 0.0;   // m, the single robot's map
    double a_alone = 0.0;  // m, robot A's own map
    double b_alone = 0.0;  // m, robot B's own map
    ModeFigures sequential, offline, fleet;
};

// The change of `rmse` on the single robot's, as a fraction (-0.25: 25% better).
double change_on_single(const DemoFigures& d, const ModeFigures& m);
// The two tests; false for a mode that did not merge.
bool within_single(const DemoFigures& d, const ModeFigures& m);
bool corrects_a(const DemoFigures& d, const ModeFigures& m);

// demo.json: the figures and the tests' outcomes per mode.
std::string figures_json(const DemoFigures& d);
// seeds.json: every seed's figures and, per mode, how many seeds merged and
// passed each test, and the median change on the single robot.
std::string seeds_json(const std::vector<DemoFigures>& runs);
// The same as a table, one row per seed, then the counts.
void print_seeds_table(std::FILE* f, const std::vector<DemoFigures>& runs);

// "N", "N-M" (M >= N) or "N,M,...": whole numbers, no seed twice, at most
// kMaxSeeds of them.
inline constexpr std::size_t kMaxSeeds = 100;
bool parse_seed_list(const std::string& text, std::vector<unsigned long long>& seeds);

}  // namespace ratslam::tools
