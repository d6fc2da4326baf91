// The daemon's per-frame path and the robot's odometry it feeds the engine,
// in ratslamd_lib so that the tests run exactly what ratslamd's event loop runs.
#pragma once

#include <cstddef>
#include <cstdint>
#include <memory>
#include <string>

#include "daemon_config.hpp"
#include "ratslam/engine.hpp"
#include "ratslam_drivers/compass.hpp"
#include "ratslam_drivers/encoders.hpp"
#include "ratslam_drivers/source.hpp"
#include "ratslam_drivers/sys.hpp"

namespace ratslam::daemon {

// The wheel encoders of [encoders] and the compass of [compass], opened once
// at start. The odometry they give is EncoderOdometry (GPIO edges) or
// CanEncoderOdometry, wrapped by CompassFusedOdometry when a compass is set;
// a compass without encoders is CompassOnlyOdometry (visual odometry moves
// the robot, the compass heads its templates).
class RobotOdometry {
public:
    RobotOdometry();
    ~RobotOdometry();
    RobotOdometry(const RobotOdometry&) = delete;
    RobotOdometry& operator=(const RobotOdometry&) = delete;

    // Opens what the configuration names (nothing with backend "none" and no
    // compass: source() stays nullptr). `edges`, if given, replaces libgpiod
    // for backend "gpiod" (tests). On failure `key` is the configuration key
    // at fault.
    bool open(const EncodersConfig& encoders, const CompassConfig& compass, drivers::Sys& sys, std::string& key,
              std::string& error, drivers::EdgeEventSource* edges = nullptr);

    drivers::OdometrySource* source() const { return source_; }
    // nullptr without a compass (fused with the wheels, or alone).
    const drivers::CompassStats* compass_stats() const;

private:
    struct Parts;
    std::unique_ptr<Parts> parts_;
    drivers::OdometrySource* source_ = nullptr;
};

// A compass that stops answering leaves the frames without a heading (the
// merges' compass checks then pass) or the wheels turning the robot alone:
// worth a warning, once per run of failed reads.
class CompassWatch {
public:
    // After a frame's read: true when it failed and the one before did not.
    bool failing_started(const drivers::CompassStats& stats) {
        const bool failing = stats.failures > failures_seen_;
        failures_seen_ = stats.failures;
        const bool started = failing && !failing_;
        failing_ = failing;
        return started;
    }

private:
    std::uint64_t failures_seen_ = 0;
    bool failing_ = false;
};

// ", compass failed F of R reads", for the status line; snprintf's count.
int compass_status(char* out, std::size_t size, const drivers::CompassStats& stats);

enum class StepResult {
    kProcessed,     // a frame went through the engine
    kNone,          // nothing to read yet
    kDisconnected,  // the camera is away (it reconnects by itself)
    kEnd,           // end of a recording
    kError,         // the frame source failed: its last_error()
};

// One frame-ready event of the event loop: reads a frame and, if one came,
// takes in the odometry source's pending input (drain()), asks it for the
// motion since the previous frame and processes the frame with that as the
// wheel odometry; without an odometry source, or with a compass alone
// (Motion::visual), the engine uses visual odometry.
// Set up once; step() neither allocates nor throws.
class FrameLoop {
public:
    FrameLoop(drivers::FrameSource& frames, drivers::OdometrySource* wheel, drivers::GreyFrame& frame, Engine& engine)
        : frames_(frames), wheel_(wheel), frame_(frame), engine_(engine) {}

    StepResult step();

    // What the last processed frame did (its odometry: what drove it).
    const FrameResult& last() const { return last_; }
    // The odometry source's drain() failed at the last processed frame (its
    // last_error()); the frame was processed with the motion counted so far.
    bool odometry_failed() const { return odometry_failed_; }

private:
    drivers::FrameSource& frames_;
    drivers::OdometrySource* wheel_;
    drivers::GreyFrame& frame_;
    Engine& engine_;
    FrameResult last_;
    bool odometry_failed_ = false;
};

}  // namespace ratslam::daemon
