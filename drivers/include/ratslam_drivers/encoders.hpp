// Wheel encoders read as GPIO edge events: two quadrature encoders (left and
// right, channels A and B each) decoded into counts and then into motion.
// The events come from an EdgeEventSource: libgpiod on the robot
// (gpiod_edge_source.hpp), a scripted sequence in the tests.
#pragma once

#include <cstdint>
#include <string>

#include "ratslam_drivers/odometry.hpp"
#include "ratslam_drivers/quadrature.hpp"
#include "ratslam_drivers/source.hpp"

namespace ratslam::drivers {

// Lines in the order sources number them.
enum EncoderLine : std::uint8_t { kLeftA = 0, kLeftB = 1, kRightA = 2, kRightB = 3, kEncoderLines = 4 };

struct EdgeEvent {
    std::int64_t t_ns = 0;  // kernel timestamp of the edge
    std::uint8_t line = 0;  // an EncoderLine
    bool rising = false;
};

class EdgeEventSource {
public:
    virtual ~EdgeEventSource() = default;
    virtual int poll_fd() const = 0;
    // Up to `max` pending events in time order, without blocking: their number
    // (0 if none), or -errno.
    virtual int read_events(EdgeEvent* out, int max) = 0;
    // Each line's level when the lines were requested.
    virtual bool initial_level(EncoderLine line) const = 0;
    virtual const std::string& last_error() const = 0;
};

class EncoderOdometry final : public OdometrySource {
public:
    EncoderOdometry(EdgeEventSource& source, const DiffDriveParams& params);

    int poll_fd() const override { return source_.poll_fd(); }
    // Reads at most kMaxBatches batches of events per call, so a flood of
    // edges (a chattering contact) cannot hold up the event loop.
    bool drain() override;
    Motion motion_until(double t) override;
    const std::string& last_error() const override { return source_.last_error(); }

    const QuadratureCounts& left() const { return left_.counts(); }
    const QuadratureCounts& right() const { return right_.counts(); }

    static constexpr int kBatch = 64;
    static constexpr int kMaxBatches = 16;

private:
    EdgeEventSource& source_;
    QuadratureDecoder left_, right_;
    WheelOdometry odometry_;
    EdgeEvent batch_[kBatch];
};

}  // namespace ratslam::drivers
