// Wheel odometry of a differential-drive robot: cumulative wheel counts in,
// the mean speeds over each frame interval out (docs/formats.md, odometry.csv).
#pragma once

#include <cstdint>
#include <string>

#include "ratslam_drivers/source.hpp"

namespace ratslam::drivers {

struct DiffDriveParams {
    double ticks_per_metre_left = 0.0;   // counts per metre of floor (x4-decoded counts for GPIO)
    double ticks_per_metre_right = 0.0;  // negative if that encoder counts backwards
    double wheel_base = 0.0;             // m, between the wheels' contact points
};

// "DiffDriveParams: wheel_base must be positive" etc.; empty if usable.
std::string check(const DiffDriveParams& params);

// The wheels as a configuration describes them.
struct WheelGeometry {
    double counts_per_revolution = 0.0;  // counts per wheel turn as counted (x4-decoded for GPIO quadrature)
    double wheel_radius_m = 0.0;
    double track_width_m = 0.0;          // between the wheels' contact points
    bool left_reversed = false;          // that encoder counts down when its wheel rolls forwards
    bool right_reversed = false;
};

// Ticks per metre = counts_per_revolution / (2 pi wheel_radius_m), negated
// for a reversed encoder; wheel_base = track_width_m.
DiffDriveParams diff_drive_params(const WheelGeometry& geometry);

// The motion that moves the left wheel by dleft and the right by dright counts
// within dt seconds. A turn to the left (right wheel faster) is positive vrot.
// dt <= 0 gives no motion.
Motion diff_drive_motion(const DiffDriveParams& params, std::int64_t dleft, std::int64_t dright,
                         double dt);

// Turns cumulative counts into per-interval motion.
class WheelOdometry {
public:
    explicit WheelOdometry(const DiffDriveParams& params) : params_(params) {}
    // Counts at time t (s). The first call only sets the reference and gives no motion.
    Motion update(std::int64_t left_total, std::int64_t right_total, double t);

private:
    DiffDriveParams params_;
    bool started_ = false;
    std::int64_t left_ = 0, right_ = 0;
    double t_ = 0.0;
};

}  // namespace ratslam::drivers
