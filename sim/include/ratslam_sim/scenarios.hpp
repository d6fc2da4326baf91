// Built-in scenarios modelled on the thesis experiments (sections 3.2, 3.3.2.4).
#pragma once

#include <cstdint>
#include <string>
#include <utility>
#include <vector>

#include "ratslam_sim/camera.hpp"
#include "ratslam_sim/dataset.hpp"
#include "ratslam_sim/robot.hpp"
#include "ratslam_sim/world.hpp"

namespace ratslam::sim {

// RatSLAM parameters written to each dataset's config.ini ([ratslam] section).
// One row per scenario in the table at the top of src/scenarios.cpp.
struct RatslamTuning {
    const char* scenario;
    int image_crop_x_min, image_crop_x_max, image_crop_y_min, image_crop_y_max;
    int template_x_size, template_y_size;
    int vt_shift_match, vt_step_match;
    double vt_match_threshold;
    // A view against a peer's templates when merging (vt_peer_match_threshold;
    // 0 = vt_match_threshold, and then not written to config.ini).
    double vt_peer_match_threshold;
    int vt_panoramic;
    double vt_normalisation;
    int vt_patch_normalise;
    int pc_dim_xy;
    double pc_cell_x_size;
    double exp_delta_pc_threshold;
    double pc_vt_inject_energy;
    // A template's decay per consecutive matched frame (vt_active_decay; 0 =
    // OpenRatSLAM's 1.0, and then not written to config.ini).
    double vt_active_decay;
    int exp_loops;
    // Loop-closure gate (0 = off, and then not written to config.ini).
    double exp_closure_gate_m, exp_closure_gate_per_m;
    // Doubtful matches of the robot's own views (exp_doubtful_match; 0 = off,
    // and then not written to config.ini).
    double exp_doubtful_match;
    // The relaxation rate of a link between two robots' experiences
    // (exp_peer_correction; 0 = its default, and then not written to
    // config.ini).
    double exp_peer_correction;
    // Joins facing back by the turn between the robots' views
    // (exp_join_view_turn; 0 = its default, on, and then not written).
    int exp_join_view_turn;
    // Visual odometry's metres per profile difference ([visual_odometry]):
    // what the simulated camera in these scenes needs, not OpenRatSLAM's
    // default 100 (with which the robots' visual odometry travelled 2.3 to
    // 4 times their wheels' distance).
    double vtrans_scaling;
};

// The tuning row of a scenario (nullptr if unknown).
const RatslamTuning* tuning_for(const std::string& scenario);
// config.ini text for a tuning row, the scenario's camera (its horizontal
// field of view, which visual odometry turns columns into radians with) and the
// robot's initial heading (rad).
std::string config_ini_text(const RatslamTuning& tuning, const CameraModel& camera, double initial_heading_rad);

struct ScenarioInfo {
    std::string name;
    std::string description;
};
std::vector<ScenarioInfo> list_scenarios();

// One robot's run in a scenario.
struct RobotRun {
    std::string name;  // "A", "B", ..., "single"
    Route route;
    OdometryNoise odometry;
    CompassNoise compass;
    RobotParams robot;
    std::uint64_t seed = 0;   // odometry/compass/pixel noise stream
    Lighting lighting;        // lighting of this run
    std::string description;  // for SOURCE.md
};

// A fully built scenario: one world and camera, several runs.
struct Scenario {
    std::string name;
    std::string description;
    std::uint64_t seed = 0;
    World world;
    CameraModel camera;
    std::vector<RobotRun> runs;  // robots in order, then "single" if any
};

// Builds a scenario (false if the name is unknown).
bool build_scenario(const std::string& name, std::uint64_t seed, Scenario& out);

// What `ratslam sim` may change in a scenario's robots.
struct RunOverrides {
    // By robot name: a fixed offset (rad) of the robot's compass from its
    // true heading at every frame, as a badly calibrated compass or one near
    // steel reads. The built-in robots' compasses have none.
    std::vector<std::pair<std::string, double>> compass_bias;
    // Each robot its own wheel calibration. The scenarios give every robot
    // the same wheel errors (a scale error and a rotation bias of one sign
    // for all), so a merge of two robots' maps never meets two robots whose
    // wheels disagree, as real robots' do. With this, each robot's scale
    // error and rotation bias are drawn uniformly within plus or minus the
    // scenario's own, from the seed and the robot's name (own_wheels()).
    // The single robot drives on the first robot's wheels (its noise its
    // own), so a merge is compared with that robot mapping the route alone.
    bool own_wheels = false;
};
// The wheel errors of robot `name` of a scenario of seed `seed` whose robots
// otherwise share `shared` (RunOverrides::own_wheels): its vtrans_scale within
// +-|shared.vtrans_scale|, its vrot_bias within +-|shared.vrot_bias|, the
// rest as shared.
OdometryNoise own_wheels(const OdometryNoise& shared, std::uint64_t seed, const std::string& name);
// The words of --wheels (ratslam sim and demo): "shared" or "own" into
// *own_wheels; false, *own_wheels untouched, for any other word.
bool parse_wheels(const std::string& word, bool* own_wheels);
const char* wheels_word(bool own_wheels);
// Applies `overrides` to the scenario's runs. False, with *error naming the
// robot and the scenario's robots, when a name is none of them; nothing is
// changed then.
bool apply_overrides(Scenario& scenario, const RunOverrides& overrides, std::string* error);

// Simulates one run: drives, renders every frame, fills config and SOURCE.md.
Dataset simulate_run(const Scenario& scenario, const RobotRun& run);

// Generates scenario `scenario` into `out_dir`: OUT/<robot>/ datasets,
// OUT/single (multi-robot scenarios) and OUT/scenario.txt. Atomic: all is
// written into a temporary sibling that is renamed into place. An existing
// out_dir is replaced only if it is empty or holds a previous scenario.txt.
// On failure returns false and sets *error (naming the file on I/O errors);
// *unknown_scenario (if given) tells a bad name from an I/O error.
// `overrides` are applied first (apply_overrides; a name none of the robots
// has is an error, and *unknown_scenario stays false).
bool generate(const std::string& scenario, const std::string& out_dir, std::uint64_t seed,
              std::string* error, bool* unknown_scenario = nullptr, const RunOverrides& overrides = {});

}  // namespace ratslam::sim
