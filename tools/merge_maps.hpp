// `ratslam merge A.map B.map -o AB.map`: the offline brain-to-brain merge. It
// finds the place the two maps share by itself (B's experiences, in the order
// B made them, matched against A's templates until a consistent run of
// matches), merges B's structure into A's (core/merge.hpp), joins the maps
// wherever else they meet (core/merge_evidence.hpp) and relaxes them.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include "ratslam/engine.hpp"
#include "ratslam/merge.hpp"
#include "ratslam/merge_evidence.hpp"
#include "ratslam/pose_graph.hpp"

namespace ratslam::tools {

// merge_main's exit status when the maps share no place (nothing written).
constexpr int kMergeNoSharedPlace = 3;

constexpr int kMaxRelaxPasses = 100000;

struct OfflineMergeOptions {
    std::string base_map, other_map, out_map;
    std::string config;      // empty: config.toml (or config.ini) beside the base map, else defaults
    std::vector<std::string> settings;  // --set KEY=VALUE, over the configuration
    std::string json;        // also write a JSON report there
    std::string out_dir;     // also write map.rsm, experiences.csv, links.csv, summary.json there
    MergeEvidenceParams evidence;
    // Relaxation passes over the joined graph: at least this many, then on
    // until the map settles, at most kMaxRelaxPasses (or relax_loops if more).
    int relax_loops = 1000;
    bool quiet = false;
};

// Where and why two maps were merged.
struct OfflineMergeReport {
    bool merged = false;
    std::uint16_t base_robot = 0, other_robot = 0;
    GlobalId base_template, other_template, base_experience, other_experience;
    double base_x = 0.0, base_y = 0.0, base_t = 0.0, other_t = 0.0;  // the matched experiences
    std::uint32_t evidence = 0, rejected = 0, candidates = 0;
    std::uint32_t joins = 0;  // links joining the maps: the matched view's, every consistent match's, closures'
    MergeTransform transform;
    // Where B came back to A's places after drifting (add_closing_joins):
    // B's experience where the run became enough, A's that it matched (and
    // where that is in the merged map), the run's g and the joins it added.
    struct Closure {
        GlobalId other_experience, base_experience;
        double base_x = 0.0, base_y = 0.0, base_t = 0.0, other_t = 0.0;
        std::uint32_t joins = 0;
        MergeTransform transform;
    };
    std::vector<Closure> closures;
    MergeResult result;
    std::uint32_t templates = 0, experiences = 0, links = 0;
    int relax_passes = 0;  // made: at least relax_loops, then until the merged map settled
    PoseGraphResult solve;  // then solved by least squares (exp_solve_at_rest)
};

// Finds the evidence and merges `other` into `base` (whose robot keeps its
// pose cells). False with an empty `error` when no consistent run was found
// (base unchanged), with `error` set when the merge itself failed.
bool merge_offline(Robot& base, const Robot& other, const Params& params, const MergeEvidenceParams& evidence,
                   int relax_loops, OfflineMergeReport& report, std::string& error);

int merge_main(int argc, char** argv);

}  // namespace ratslam::tools
