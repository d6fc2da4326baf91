// Host-side sources that drive the daemon through the same FrameSource /
// OdometrySource path as the hardware: a recorded dataset (replayed through
// ratslam_io's reader, docs/formats.md) or the simulator (ratslam_sim's
// scenarios). Paced by a timerfd at the recording's own frame times (times a
// rate factor), or unpaced (poll_fd() -1: every read is ready).
//
// Part of ratslam_drivers_host (needs OpenCV through ratslam_io), not of the
// robot's build.
#pragma once

#include <cstdint>
#include <memory>
#include <string>
#include <vector>

#include "ratslam_drivers/source.hpp"
#include "ratslam_drivers/sys.hpp"

namespace ratslam::drivers {

// The odometry of the frame a playback source read last.
class RecordedOdometry final : public OdometrySource {
public:
    int poll_fd() const override { return -1; }
    bool drain() override { return true; }
    Motion motion_until(double) override { return current_; }
    const std::string& last_error() const override { return error_; }
    void set(const Motion& m) { current_ = m; }

private:
    Motion current_;
    std::string error_;
};

// Frames and odometry of a recording, stepped through in order.
class Playback : public FrameSource {
public:
    // rate: 1 = the recording's speed, 2 = twice as fast, 0 = as fast as the reader goes.
    Playback(Sys& sys, double rate);
    ~Playback() override;
    Playback(const Playback&) = delete;
    Playback& operator=(const Playback&) = delete;

    int poll_fd() const override { return rate_ > 0.0 ? timer_fd_ : -1; }
    int width() const override { return width_; }
    int height() const override { return height_; }
    ReadResult read(GreyFrame& out) override;
    const std::string& last_error() const override { return error_; }
    RecordedOdometry& odometry() { return odometry_; }
    std::size_t position() const { return index_; }
    // At set-up, before the first read: steps over the first `count` frames
    // unpaced (a restarted daemon continuing a recording where its map left
    // off); the next read is due at once. kFrame, or kEnd/kError if the
    // recording is shorter or unreadable. `scratch` as for read().
    ReadResult skip(std::size_t count, GreyFrame& scratch);

protected:
    // Opens the pacing timer (at set-up); false with `error` set.
    bool start(int width, int height, std::string& error);
    // Fills `out` with frame `index_` and its odometry; kEnd past the last.
    virtual ReadResult next(GreyFrame& out, Motion& motion) = 0;
    std::string error_;
    std::size_t index_ = 0;

private:
    Sys& sys_;
    double rate_;
    int timer_fd_ = -1;
    int width_ = 0, height_ = 0;
    bool have_t_ = false;
    double last_t_ = 0.0;
    RecordedOdometry odometry_;
};

// A dataset directory or video with its odometry (ratslam_io's DatasetReader).
// The reader decodes each image with OpenCV, which allocates; this is a host
// source, the robot's frame path is the camera's.
class DatasetPlayback final : public Playback {
public:
    DatasetPlayback(Sys& sys, double rate);
    ~DatasetPlayback() override;
    bool open(const std::string& path, std::string& error);

private:
    ReadResult next(GreyFrame& out, Motion& motion) override;
    struct Reader;
    std::unique_ptr<Reader> reader_;
};

// One robot's run of a simulator scenario, rendered in full at open.
class SimPlayback final : public Playback {
public:
    SimPlayback(Sys& sys, double rate);
    ~SimPlayback() override;
    // scenario: a name from ratslam_sim's list_scenarios(); run: "A", "B", ..., "single"
    // (empty = the first).
    bool open(const std::string& scenario, const std::string& run, std::uint64_t seed,
              std::string& error);

private:
    ReadResult next(GreyFrame& out, Motion& motion) override;
    struct Run;
    std::unique_ptr<Run> run_;
};

}  // namespace ratslam::drivers
