#include "frame_loop.hpp"

#include <cinttypes>
#include <cstdio>

#include "ratslam_drivers/can_encoders.hpp"
#include "ratslam_drivers/gpiod_edge_source.hpp"

namespace ratslam::daemon {

struct RobotOdometry::Parts {
#ifdef RATSLAM_HAVE_GPIOD
    std::unique_ptr<drivers::GpiodEdgeSource> gpiod;
#endif
    std::unique_ptr<drivers::EncoderOdometry> gpio;
    std::unique_ptr<drivers::CanEncoderOdometry> can;
    std::unique_ptr<drivers::Magnetometer> magnetometer;
    std::unique_ptr<drivers::CompassFusedOdometry> fused;
    std::unique_ptr<drivers::CompassOnlyOdometry> compass_only;
};

namespace {

bool open_magnetometer(const CompassConfig& compass, drivers::Sys& sys, std::unique_ptr<drivers::Magnetometer>& out,
                       std::string& key, std::string& error) {
    out = std::make_unique<drivers::Magnetometer>(sys);
    if (out->open(compass.chip, compass.i2c_bus, error)) return true;
    key = error.find(": open: ") != std::string::npos ? "i2c_bus" : "chip";
    return false;
}

}  // namespace

RobotOdometry::RobotOdometry() : parts_(std::make_unique<Parts>()) {}
RobotOdometry::~RobotOdometry() = default;

bool RobotOdometry::open(const EncodersConfig& encoders, const CompassConfig& compass, drivers::Sys& sys,
                         std::string& key, std::string& error, drivers::EdgeEventSource* edges) {
    source_ = nullptr;
    parts_ = std::make_unique<Parts>();
    if (encoders.backend == EncoderBackend::kNone) {
        // Visual odometry moves the robot; a compass gives its templates the heading.
        if (!compass.enabled) return true;
        if (!open_magnetometer(compass, sys, parts_->magnetometer, key, error)) return false;
        parts_->compass_only =
            std::make_unique<drivers::CompassOnlyOdometry>(*parts_->magnetometer, compass.hard_iron, compass.z_down);
        source_ = parts_->compass_only.get();
        return true;
    }
    const drivers::DiffDriveParams drive = drivers::diff_drive_params(encoders.geometry);
    if (const std::string problem = drivers::check(drive); !problem.empty()) {
        key = "counts_per_revolution";
        error = problem;
        return false;
    }
    drivers::OdometrySource* wheels = nullptr;
    if (encoders.backend == EncoderBackend::kCan) {
        parts_->can = std::make_unique<drivers::CanEncoderOdometry>(sys, drive);
        if (!parts_->can->open(encoders.can, error)) {
            key = "can_interface";
            return false;
        }
        wheels = parts_->can.get();
    } else {
        if (edges == nullptr) {
#ifdef RATSLAM_HAVE_GPIOD
            parts_->gpiod = std::make_unique<drivers::GpiodEdgeSource>();
            if (!parts_->gpiod->open(encoders.gpio, error)) {
                key = error.find(" line ") != std::string::npos ? "gpio_lines" : "gpio_chip";
                return false;
            }
            edges = parts_->gpiod.get();
#else
            key = "backend";
            error = "\"gpiod\": built without libgpiod";
            return false;
#endif
        }
        parts_->gpio = std::make_unique<drivers::EncoderOdometry>(*edges, drive);
        wheels = parts_->gpio.get();
    }
    if (compass.enabled) {
        if (!open_magnetometer(compass, sys, parts_->magnetometer, key, error)) return false;
        parts_->fused = std::make_unique<drivers::CompassFusedOdometry>(
            *wheels, *parts_->magnetometer, compass.hard_iron, compass.fusion_gain_per_s, compass.z_down);
        wheels = parts_->fused.get();
    }
    source_ = wheels;
    return true;
}

const drivers::CompassStats* RobotOdometry::compass_stats() const {
    if (parts_->fused) return &parts_->fused->stats();
    return parts_->compass_only ? &parts_->compass_only->stats() : nullptr;
}

int compass_status(char* out, std::size_t size, const drivers::CompassStats& stats) {
    return std::snprintf(out, size, ", compass failed %" PRIu64 " of %" PRIu64 " reads", stats.failures, stats.reads);
}

StepResult FrameLoop::step() {
    switch (frames_.read(frame_)) {
    case drivers::ReadResult::kFrame: break;
    case drivers::ReadResult::kNone: return StepResult::kNone;
    case drivers::ReadResult::kDisconnected: return StepResult::kDisconnected;
    case drivers::ReadResult::kEnd: return StepResult::kEnd;
    case drivers::ReadResult::kError: return StepResult::kError;
    }
    const ImageView view{frame_.pixels.data(), frame_.width, frame_.height, frame_.width};
    if (wheel_ == nullptr) {
        last_ = engine_.process(view, frame_.t, nullptr);
        return StepResult::kProcessed;
    }
    // Whatever arrived since the loop last drained belongs to this interval.
    odometry_failed_ = !wheel_->drain();
    const drivers::Motion m = wheel_->motion_until(frame_.t);
    Odometry odometry{m.vtrans, m.vrot, m.compass};
    odometry.visual = m.visual;
    last_ = engine_.process(view, frame_.t, &odometry);
    return StepResult::kProcessed;
}

}  // namespace ratslam::daemon
