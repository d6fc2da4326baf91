// Visual odometry from column intensity profiles (OpenRatSLAM's method),
// driven by the frames' own timestamps.
#pragma once

#include <limits>
#include <vector>

#include "ratslam/image.hpp"
#include "ratslam/params.hpp"

namespace ratslam {

// No compass reading (Odometry::compass, TemplateStore::Info::compass).
inline constexpr double kNoCompass = std::numeric_limits<double>::quiet_NaN();

struct Odometry {
    double vtrans = 0.0;  // m/s
    double vrot = 0.0;    // rad/s, counter-clockwise positive
    // The robot's heading from a compass at this frame (rad, counter-clockwise,
    // in the world's frame: the same for every robot), NaN without one. It
    // moves nothing (the wheels' vrot is already fused with it): a template
    // keeps it, so that a merge can check two robots faced the same way.
    double compass = kNoCompass;
    // The speeds are the camera's: Robot::process measures them by visual
    // odometry and keeps the compass. A robot with a compass but no wheel
    // encoders passes {0, 0, heading, true}; a frame's result says which
    // source moved the robot.
    bool visual = false;
};

// Visual odometry's turns headed by a compass (a complementary filter).
// Visual odometry turns in whole image columns a frame, so turns slower than
// that read as none (`ratslam calibrate-vo` counts them); a compass does not
// drift. Each frame the heading integrated from the camera's turn moves the
// fraction 1 - exp(-gain dt) of its disagreement with the compass towards
// it, and the turn reported is the one that gets it there. The daemon fuses
// wheels the same way (drivers::HeadingFusion; the drivers do not depend on
// the engine).
class CompassHeading {
public:
    // The turn rate (rad/s) over dt given visual odometry's `vrot` and the
    // compass at its end (NaN: none; the heading then follows vrot alone).
    // The first reading only sets the heading. gain_per_s <= 0 or dt <= 0:
    // vrot unchanged.
    double fuse(double vrot, double compass, double dt, double gain_per_s);
    // The motion is not known (an odometry gap): the next reading sets the
    // heading again, rather than turning the robot by the difference at once.
    void restart() { started_ = false; }

    bool started() const { return started_; }
    double heading() const { return heading_; }
    // State, for map files.
    void restore(bool started, double heading) {
        started_ = started;
        heading_ = heading;
    }

private:
    bool started_ = false;
    double heading_ = 0.0;
};

class VisualOdometry {
public:
    // Largest profile shift tried, in columns (OpenRatSLAM uses 40).
    static constexpr int kMaxShift = 40;

    VisualOdometry(const VisualOdometryParams& params, int image_width, int image_height);

    // Speeds over the interval since the previous frame. The first frame (and
    // any frame with dt <= 0) only primes the profiles and reports zero
    // motion: it is never compared with an empty profile.
    Odometry process(const ImageView& image, double dt);

    bool primed() const { return primed_; }
    // State, for map files.
    const std::vector<float>& trans_profile() const { return trans_prev_; }
    const std::vector<float>& rot_profile() const { return rot_prev_; }
    void restore(bool primed, const std::vector<float>& trans, const std::vector<float>& rot);

    // Best shift of `cur` against `prev` (columns, cur[x] ~ prev[x - shift])
    // within +-max_shift, and the mean absolute difference there. The overlap
    // never falls below half the profile.
    static void compare(const std::vector<float>& prev, const std::vector<float>& cur, int max_shift, int& shift,
                        float& difference);

private:
    struct Region {
        int x0, x1, y0, y1;
    };
    static void profile(const ImageView& image, Region r, std::vector<float>& out);

    VisualOdometryParams p_;
    int width_;
    Region trans_region_, rot_region_;
    std::vector<float> trans_cur_, trans_prev_, rot_cur_, rot_prev_;
    bool primed_ = false;
};

}  // namespace ratslam
