#include "frame_loop.hpp"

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
};

RobotOdometry::RobotOdometry() : parts_(std::make_unique<Parts>()) {}
RobotOdometry::~RobotOdometry() = default;

bool RobotOdometry::open(const EncodersConfig& encoders, const CompassConfig& compass, drivers::Sys& sys,
                         std::string& key, std::string& error, drivers::EdgeEventSource* edges) {
    source_ = nullptr;
    parts_ = std::make_unique<Parts>();
    if (encoders.backend == EncoderBackend::kNone) return true;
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
        parts_->magnetometer = std::make_unique<drivers::Magnetometer>(sys);
        if (!parts_->magnetometer->open(compass.chip, compass.i2c_bus, error)) {
            key = error.find(": open: ") != std::string::npos ? "i2c_bus" : "chip";
            return false;
        }
        parts_->fused = std::make_unique<drivers::CompassFusedOdometry>(
            *wheels, *parts_->magnetometer, compass.hard_iron, compass.fusion_gain_per_s, compass.z_down);
        wheels = parts_->fused.get();
    }
    source_ = wheels;
    return true;
}

const drivers::CompassStats* RobotOdometry::compass_stats() const {
    return parts_->fused ? &parts_->fused->stats() : nullptr;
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
    const Odometry odometry{m.vtrans, m.vrot, m.compass};
    last_ = engine_.process(view, frame_.t, &odometry);
    return StepResult::kProcessed;
}

}  // namespace ratslam::daemon
