// `ratslam replay`: runs recorded datasets through the engine frame by frame.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include "ratslam/engine.hpp"
#include "ratslam/merge_evidence.hpp"
#include "ratslam/pose_graph.hpp"
#include "shared_session.hpp"
#include "ratslam/params.hpp"
#include "ratslam_io/config.hpp"
#include <nlohmann/json_fwd.hpp>

namespace ratslam::tools {

struct ReplayOptions {
    std::string dataset;
    std::string config;       // empty: DATASET/config.ini if present, else defaults
    std::vector<std::string> settings;  // --set KEY=VALUE, over the configuration
    std::string out_dir;      // empty: write nothing but the summary on stdout
    std::string resume_map;   // continue from this map file
    std::string shared_map;   // start from another robot's shared structure (sequential sessions)
    std::string image_topic;  // a bag's image topic; empty: from the config's topic_root
    std::string odom_topic;   // a bag's odometry topic; empty: <topic_root>/odom if present
    MergeEvidenceParams merge;
    std::uint16_t robot_id = 0;
    bool visual_odometry = false;
    bool moved = false;       // with resume_map: the first frame is an odometry gap
    bool look_back = true;    // with shared_map: unmerged at the end, look for the place in the maps (--no-look-back)
    bool progress = true;     // a progress bar when stderr is a terminal
    bool quiet = false;       // no summary on stdout
};

// The experience map as experiences.csv and links.csv (docs/formats.md).
std::string experiences_csv(const SharedMap& map);
std::string links_csv(const SharedMap& map);
// A loop closure the robot made: at time t (frame), a link from -> to.
struct ClosureRecord {
    double t;
    std::size_t frame;
    std::uint32_t from, to;
};
// loop_closures.csv (docs/formats.md).
std::string closures_csv(const SharedMap& map, const std::vector<ClosureRecord>& closures);
// The robot's map-frame pose at each frame (TUM format), from its relative
// poses; frames before its first experience are left out.
std::string trajectory_tum(const SharedMap& map, const std::vector<double>& times,
                           const std::vector<RelativePose>& poses);

// The joins found after a merge, as summary.json's merge and fleet.json's
// robots give them (docs/formats.md).
nlohmann::ordered_json meetings_json(const MeetingCounters& meetings);

// Per-stage timing summary, milliseconds per frame.
struct StageTiming {
    const char* name = "";
    double median_ms = 0.0, p95_ms = 0.0;
    std::size_t samples = 0;
};

// A sequential session's maps at its merge, beside its map: the robot's own as
// it was, and the shared one just after the merge.
constexpr const char* kMergeOwnMap = "merge-own.rsm";
constexpr const char* kMergeSharedMap = "merge-shared.rsm";

struct ReplaySummary {
    std::string dataset;
    std::uint16_t robot_id = 0;
    std::size_t frames = 0;
    std::uint32_t templates = 0, experiences = 0, links = 0, loop_closures = 0;
    std::uint32_t templates_refused = 0, experiences_refused = 0, links_refused = 0;
    std::uint32_t closures_gated = 0;  // closures refused by the loop-closure gate
    std::uint32_t switches_doubted = 0;  // doubtful waiting switches dropped (exp_doubtful_match, _peer_m)
    std::uint32_t odometry_gaps = 0;  // frames after a gap in the odometry (odometry_gaps.csv)
    std::uint32_t tracks_lost = 0;    // gaps that left the current experience
    std::uint32_t steps_keeping_travel = 0;  // steps onto a view's first sight that kept the travel past it
    double travel_kept_m = 0.0;              // that travel, summed
    std::vector<StageTiming> stages;  // visual odometry (if used), local view, pose cells, experience map, frame
    double wall_s = 0.0;
    bool shared = false, merged = false;
    MergeEvent merge;
    std::uint32_t merge_rejected = 0;
    MeetingCounters meetings;  // joins found after the merge
    PoseGraphResult solve;     // the map solved at rest, after the last frame
    std::uint32_t solves_standing_still = 0;  // before it: Robot::solve_if_at_rest
};

// Runs a replay; returns the process exit code (0 ok, 1 bad input, 2 bad use)
// after printing any error to stderr.
int run_replay(const ReplayOptions& options, ReplaySummary* summary_out = nullptr);

// The command line front end (argv[0] = "replay").
int replay_main(int argc, char** argv);

// Resolves the configuration the way replay does (explicit file, else the
// dataset's config.ini, else the defaults), then applies `settings` (`--set
// KEY=VALUE`, in order) over it. Prints errors; false on failure.
bool resolve_config(const std::string& explicit_path, const std::string& dataset,
                    const std::vector<std::string>& settings, Params& params, io::GeneralConfig& general,
                    std::string& used_path);
// How messages name the configuration resolve_config used: its file, or
// "default configuration" when there was none.
inline std::string config_label(const std::string& used_path) {
    return used_path.empty() ? "default configuration" : used_path;
}
// `--set KEY=VALUE` as the command line gives it: checked at once (key, type and
// range; false with the error printed as `tool`'s), then kept in `settings`.
bool add_setting(const char* tool, const char* setting, std::vector<std::string>& settings);
// Applies checked settings in order. Prints errors; false on failure.
bool apply_settings(const std::vector<std::string>& settings, Params& params, io::GeneralConfig& general);

}  // namespace ratslam::tools
