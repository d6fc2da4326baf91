// Pairing odometry messages with camera frames by timestamp (docs/formats.md,
// "ROS 1 bags"): each odometry message's speeds hold from its stamp until the
// next message's stamp, and a frame takes the mean of that signal over the
// interval from the previous frame's stamp to its own.
//
// This header is also compiled as C++17 (the ROS message headers need it).
#pragma once

#include <cstddef>
#include <vector>

namespace ratslam::io {

// One odometry message: its stamp (s) and its speeds (m/s, rad/s CCW).
struct TwistSample {
    double t = 0.0;
    double vtrans = 0.0;
    double vrot = 0.0;
};

struct MeanSpeeds {
    double vtrans = 0.0;
    double vrot = 0.0;
};

// The odometry of one recording, sorted by stamp, queried for frames in
// increasing time.
class OdometryTrack {
public:
    // Sorts the samples by stamp; of samples with the same stamp the one
    // given last wins (it is the newer report of that instant).
    explicit OdometryTrack(std::vector<TwistSample> samples);

    // Mean speeds over (t0, t1], t0 < t1: each sample's speeds count for the
    // part of the interval between its stamp and the next sample's; before
    // the first sample the robot stands still. When one sample covers the
    // whole interval its speeds are returned exactly (no rounding).
    MeanSpeeds mean(double t0, double t1) const;

    std::size_t size() const { return samples_.size(); }

private:
    std::vector<TwistSample> samples_;
};

}  // namespace ratslam::io
