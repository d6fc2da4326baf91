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
