// Differential-drive robot following a scripted route, with noisy wheel
// odometry and a noisy compass.
#pragma once

#include <cstdint>
#include <vector>

#include "ratslam_sim/world.hpp"

namespace ratslam::sim {

// A route: a dense polyline (points about 2 cm apart) with its cumulative length.
struct Route {
    std::vector<Vec2> points;
    std::vector<double> s;  // arc length at each point

    double length() const { return s.empty() ? 0.0 : s.back(); }
    // Point at arc length `at` (clamped to the route).
    Vec2 at(double at) const;
    // Unit tangent at arc length `at`.
    Vec2 tangent(double at) const;
    // Smallest distance from p to the route.
    double distance_to(Vec2 p) const;

    // Waypoints joined by straight lines, each interior corner rounded by a
    // circular arc of radius `corner_radius` (shrunk where the legs are short).
    static Route from_waypoints(const std::vector<Vec2>& waypoints, double corner_radius);
    // An ellipse centred at c with semi-axes a, b, from parameter angle
    // `from` to `to` (rad, to > from = counter-clockwise).
    static Route ellipse(Vec2 c, double a, double b, double from, double to);
    // This route followed by `next` (joined by a straight line if they do not meet).
    Route then(const Route& next) const;
};

struct RobotParams {
    double max_speed = 0.5;      // m/s
    double max_turn_rate = 0.8;  // rad/s
    double max_accel = 0.5;      // m/s^2
    double max_turn_accel = 2.0; // rad/s^2
    double lookahead = 0.35;     // m, pure-pursuit look-ahead distance
    double frame_rate = 10.0;    // Hz: camera, odometry and ground-truth rate
    int max_frames = 5000;       // safety cap
};

// Wheel odometry errors: reported vtrans = true*(1 + vtrans_scale) + N(0, vtrans_sigma),
// reported vrot = true*(1 + vrot_scale) + vrot_bias + N(0, vrot_sigma).
struct OdometryNoise {
    double vtrans_scale = 0.0;
    double vtrans_sigma = 0.0;  // m/s
    double vrot_scale = 0.0;
    double vrot_bias = 0.0;     // rad/s
    double vrot_sigma = 0.0;    // rad/s
};

struct CompassNoise {
    double sigma = 0.0;  // rad
    double bias = 0.0;   // rad
};

// One frame's record.
struct Sample {
    double t = 0.0;
    double x = 0.0, y = 0.0, th = 0.0;       // ground truth (th unwrapped)
    double vtrans_true = 0.0, vrot_true = 0.0;  // mean speeds since the previous frame
    double vtrans = 0.0, vrot = 0.0;            // reported odometry
    double compass = 0.0;                       // reported heading, wrapped to (-pi, pi]
};

// Drives the route from its start (heading along its first tangent, at rest)
// to its end with a pure-pursuit controller under the speed, turn-rate and
// acceleration limits. Within each frame interval the commanded (v, w) is
// constant and the motion is the exact arc. Row 0 is the start pose at t = 0
// with zero speeds.
std::vector<Sample> drive(const Route& route, const RobotParams& robot,
                          const OdometryNoise& odo, const CompassNoise& compass,
                          std::uint64_t seed);

// Angle wrapped to (-pi, pi].
double wrap_angle(double a);

}  // namespace ratslam::sim
