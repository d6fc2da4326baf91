// `ratslam fleet`: several robots' recordings played at the same time in one
// process, each robot with its own engine (FleetMember), sharing only through
// the deltas they publish: the exchange the peer-to-peer network carries.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include "ratslam/fleet.hpp"

namespace ratslam::tools {

struct FleetOptions {
    std::vector<std::string> datasets;  // robot i (id i) plays datasets[i]
    std::string config;                 // every robot's; empty: each dataset's config.ini, else defaults
    std::vector<std::string> settings;  // --set KEY=VALUE, over every robot's configuration
    std::string out_dir;                // empty: write nothing but the summary
    FleetParams fleet;
    double latency_s = 0.0;             // a delta reaches the peers this long after it was made
    int settle_frames = 2000;           // most idle ticks after the recordings end, until settled
    bool visual_odometry = false;       // every robot on visual odometry (--odometry visual)
    bool quiet = false;
};

struct FleetRobotSummary {
    std::string name;                   // the dataset's directory name
    std::uint16_t id = 0;
    std::size_t frames = 0;
    std::uint32_t templates = 0, experiences = 0, links = 0, loop_closures = 0;
    std::uint32_t odometry_gaps = 0, tracks_lost = 0;  // odometry_gaps.csv frames; those that lost track
    bool visual_odometry = false;       // mapped with visual odometry
    std::vector<FleetMerge> merges;
    FleetCounters counters;
    std::uint32_t rejected_matches = 0;
    std::uint32_t closures_gated = 0;    // refused by the loop-closure gate (exp_closure_gate_m)
    std::uint32_t switches_doubted = 0;  // doubtful waiting switches dropped (exp_doubtful_match, _peer_m)
    MeetingCounters meetings;           // joins found after its merges
    std::uint64_t digest = 0;           // structure_digest of its final map
};

struct FleetSummary {
    std::vector<FleetRobotSummary> robots;
    std::uint64_t deltas = 0, delta_bytes = 0;  // published (template pixels counted raw)
    bool converged = false;                     // every robot holds the same structure
    bool settled = false;                       // every robot's map settled (ExperienceMap::settled)
    int settle_ticks = 0;                       // idle ticks after the recordings it took
    double wall_s = 0.0;
};

// A robot's map just before (shared = false) or just after one of its merges,
// of robot `peer`, beside its map.rsm: "merge-P-own.rsm", "merge-P-shared.rsm".
std::string fleet_merge_map_name(std::uint16_t peer, bool shared);

// Returns the process exit code (0 ok, 1 bad input, 2 bad use).
int run_fleet(const FleetOptions& options, FleetSummary* summary = nullptr);
int fleet_main(int argc, char** argv);

}  // namespace ratslam::tools
