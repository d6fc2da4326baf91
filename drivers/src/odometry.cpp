#include "ratslam_drivers/odometry.hpp"

#include <cmath>

namespace ratslam::drivers {

std::string check(const DiffDriveParams& params) {
    auto usable = [](double v) { return std::isfinite(v) && v != 0.0; };
    if (!usable(params.ticks_per_metre_left)) return "DiffDriveParams: ticks_per_metre_left must be finite and non-zero";
    if (!usable(params.ticks_per_metre_right)) return "DiffDriveParams: ticks_per_metre_right must be finite and non-zero";
    if (!(params.wheel_base > 0.0) || !std::isfinite(params.wheel_base)) return "DiffDriveParams: wheel_base must be positive";
    return {};
}

DiffDriveParams diff_drive_params(const WheelGeometry& g) {
    constexpr double kTwoPi = 6.283185307179586476925;
    const double per_metre = g.counts_per_revolution / (kTwoPi * g.wheel_radius_m);
    return {g.left_reversed ? -per_metre : per_metre, g.right_reversed ? -per_metre : per_metre, g.track_width_m};
}

Motion diff_drive_motion(const DiffDriveParams& params, std::int64_t dleft, std::int64_t dright,
                         double dt) {
    if (!(dt > 0.0)) return {};
    const double left = static_cast<double>(dleft) / params.ticks_per_metre_left;
    const double right = static_cast<double>(dright) / params.ticks_per_metre_right;
    return {(left + right) / 2.0 / dt, (right - left) / params.wheel_base / dt};
}

Motion WheelOdometry::update(std::int64_t left_total, std::int64_t right_total, double t) {
    Motion m;
    if (started_) m = diff_drive_motion(params_, left_total - left_, right_total - right_, t - t_);
    started_ = true;
    left_ = left_total;
    right_ = right_total;
    t_ = t;
    return m;
}

}  // namespace ratslam::drivers
