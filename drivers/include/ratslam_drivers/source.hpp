// The interfaces the daemon's one event loop polls. Every source (a V4L2
// camera, a recorded dataset, the simulator; wheel encoders, a CAN bus) is
// set up once with buffers sized there, then exposes a file descriptor to poll
// and a non-blocking read that neither allocates nor throws.
#pragma once

#include <cstddef>
#include <cstdint>
#include <limits>
#include <string>
#include <vector>

namespace ratslam::drivers {

// One 8-bit grey image with its capture time.
struct GreyFrame {
    int width = 0;
    int height = 0;
    double t = 0.0;              // seconds, on the source's clock (CLOCK_MONOTONIC for V4L2)
    std::uint32_t sequence = 0;  // the source's frame counter
    std::vector<std::uint8_t> pixels;  // width * height bytes, row-major

    // Sizes the pixel buffer once, at set-up; reads then never reallocate it.
    void allocate(int w, int h) {
        width = w;
        height = h;
        pixels.assign(static_cast<std::size_t>(w) * static_cast<std::size_t>(h), 0);
    }
};

// What a read produced.
enum class ReadResult {
    kFrame,         // `out` holds a new frame
    kNone,          // nothing ready yet (poll again)
    kEnd,           // the source is exhausted (end of a recording)
    kDisconnected,  // the device went away; the source retries on its own (poll its fd)
    kError,         // a persistent error; last_error() says which
};

class FrameSource {
public:
    virtual ~FrameSource() = default;
    // The descriptor to poll for POLLIN, or -1 when a read is always ready
    // (an unpaced replay). It may change after a read (a reconnected camera).
    virtual int poll_fd() const = 0;
    virtual int width() const = 0;
    virtual int height() const = 0;
    // Non-blocking. `out` must have been allocated to width() x height().
    virtual ReadResult read(GreyFrame& out) = 0;
    virtual const std::string& last_error() const = 0;
};

// Motion over an interval, as in a dataset's odometry.csv (docs/formats.md).
struct Motion {
    double vtrans = 0.0;  // m/s, mean over the interval
    double vrot = 0.0;    // rad/s counter-clockwise, mean over the interval
    // The heading at the interval's end from a compass (rad, counter-clockwise,
    // in the world's frame, as compass.csv), NaN without one.
    double compass = std::numeric_limits<double>::quiet_NaN();
    // The source measures no motion (a compass alone): the camera's visual
    // odometry moves the robot, vtrans and vrot are not used.
    bool visual = false;
};

class OdometrySource {
public:
    virtual ~OdometrySource() = default;
    // The descriptor to poll for POLLIN (encoder events, CAN frames), or -1
    // when there is nothing to drain.
    virtual int poll_fd() const = 0;
    // Takes in whatever arrived (non-blocking); returns false on a persistent error.
    virtual bool drain() = 0;
    // The mean motion since the previous call, for a frame at time t (s).
    virtual Motion motion_until(double t) = 0;
    virtual const std::string& last_error() const = 0;
};

// Another source's compass with the camera's motion: each Motion of `inner`
// marked `visual` (a recording replayed with visual odometry keeps its
// compass.csv, as `ratslam replay --odometry visual` does).
class CompassOf final : public OdometrySource {
public:
    explicit CompassOf(OdometrySource& inner) : inner_(inner) {}
    int poll_fd() const override { return inner_.poll_fd(); }
    bool drain() override { return inner_.drain(); }
    Motion motion_until(double t) override {
        Motion m = inner_.motion_until(t);
        m.visual = true;
        return m;
    }
    const std::string& last_error() const override { return inner_.last_error(); }

private:
    OdometrySource& inner_;
};

}  // namespace ratslam::drivers
