// `ratslam calibrate-vo`: fits visual odometry's translation scale
// (vtrans_scaling) to a recording's wheel odometry, so that a robot (or a
// dataset) mapped by its camera alone travels as far as its wheels say, and
// checks its rotation against theirs. OpenRatSLAM leaves vtrans_scaling to be
// tuned by hand; its meaning (a profile difference's metres) depends on the
// camera and the scene, not on anything a user can measure.
#pragma once

#include <cstddef>
#include <string>
#include <vector>

namespace ratslam::tools {

struct VoCalibrationOptions {
    std::string dataset;
    std::string config;                 // empty: DATASET/config.ini if present, else defaults
    std::vector<std::string> settings;  // --set KEY=VALUE, over the configuration
    std::string json;                   // empty: no JSON
};

// What one pass over the recording measured. Frames after an odometry gap,
// and the first one, say nothing and are left out.
struct VoCalibration {
    std::size_t frames = 0;
    // Frames the wheels moved on (|vtrans| * dt >= kMovingM) and their travel
    // (m) by the wheels and by visual odometry at the configured scaling
    // without its vtrans_max cap.
    std::size_t moving = 0;
    double wheel_travel_m = 0.0, vo_travel_m = 0.0;
    double vtrans_scaling = 0.0, vtrans_max = 0.0;  // configured
    double fitted_vtrans_scaling = 0.0;             // the wheels' travel over the moving frames
    std::size_t capped = 0;  // moving frames the fitted scaling would cap at vtrans_max
    // Frames the wheels did not move on, and visual odometry's travel there
    // (m, at the fitted scaling): what it reads into a robot standing still.
    std::size_t still = 0;
    double still_vo_travel_m = 0.0;
    // Rotation, checked, not fitted: camera_fov_deg is the lens's, and
    // visual odometry measures turns in whole columns of it a frame, so a
    // turn slower than a column a frame reads as none whatever the scale.
    // Turns (rad) summed as magnitudes by the wheels and by visual odometry,
    // and the frames the wheels turned on (by at least a tenth of a column)
    // that visual odometry read as straight.
    double wheel_turn_rad = 0.0, vo_turn_rad = 0.0;
    double camera_fov_deg = 0.0, deg_per_column = 0.0;
    std::size_t turning = 0, turning_read_straight = 0;
};

// A frame moved if its wheels travelled at least this far (m).
constexpr double kMovingM = 1e-3;

// Returns the process exit code (0 fitted, 1 bad input, 3 nothing to fit:
// the wheels never moved, or visual odometry saw no change) after printing
// any error to stderr.
int run_calibrate_vo(const VoCalibrationOptions& options, VoCalibration* out = nullptr);

// The command line front end (argv[0] = "calibrate-vo").
int calibrate_vo_main(int argc, char** argv);

}  // namespace ratslam::tools
