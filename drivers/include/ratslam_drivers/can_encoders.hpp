// Wheel encoder counts arriving as SocketCAN frames (a motor controller that
// reports its counters on the bus). Where each wheel's count sits is
// configured: the frame id, the byte offset and width in the payload, the byte
// order and signedness, and whether it is a running counter (which wraps at
// its width) or the ticks since the controller's previous report.
#pragma once

#include <linux/can.h>

#include <cstdint>
#include <string>

#include "ratslam_drivers/odometry.hpp"
#include "ratslam_drivers/source.hpp"
#include "ratslam_drivers/sys.hpp"

namespace ratslam::drivers {

struct CanCounterField {
    std::uint32_t id = 0;      // 11-bit id, or 29-bit with `extended`
    bool extended = false;
    unsigned offset = 0;       // first payload byte
    unsigned width = 2;        // bytes, 1 to 4
    bool big_endian = false;
    bool is_signed = false;
    bool is_delta = false;     // ticks since the previous report, instead of a running counter
};

// "left: offset 7 + width 2 exceeds the 8-byte payload" etc.; empty if usable.
std::string check(const CanCounterField& field, const std::string& name);

// The field's value in `frame`, sign-extended if it is signed. False if the
// frame is not this field's: another id, a remote or error frame, or too short.
bool parse_counter(const CanCounterField& field, const can_frame& frame, std::int64_t& value);

// A wheel's running count from its reports. A running counter of `width`
// bytes wraps; each change is taken as the shortest step modulo 2^(8 width),
// so it must move by less than half its range between two reports.
class WheelCount {
public:
    explicit WheelCount(const CanCounterField& field) : field_(field) {}
    void report(std::int64_t value);
    std::int64_t total() const { return total_; }

private:
    CanCounterField field_;
    bool started_ = false;
    std::int64_t last_ = 0;
    std::int64_t total_ = 0;
};

struct CanEncoderConfig {
    std::string interface = "can0";
    CanCounterField left, right;
};

struct CanStats {
    std::uint64_t frames = 0;   // frames read
    std::uint64_t used = 0;     // frames that carried a wheel's count
};

class CanEncoderOdometry final : public OdometrySource {
public:
    CanEncoderOdometry(Sys& sys, const DiffDriveParams& params);
    ~CanEncoderOdometry() override;
    CanEncoderOdometry(const CanEncoderOdometry&) = delete;
    CanEncoderOdometry& operator=(const CanEncoderOdometry&) = delete;

    // socket(PF_CAN, SOCK_RAW, CAN_RAW), non-blocking, bound to the interface,
    // filtered to the two ids. Errors name the interface or the field.
    bool open(const CanEncoderConfig& config, std::string& error);
    void close();

    int poll_fd() const override { return fd_; }
    // Reads at most kMaxFramesPerDrain frames per call.
    bool drain() override;
    Motion motion_until(double t) override;
    const std::string& last_error() const override { return error_; }

    // Takes in one frame (what drain() does with each frame read).
    void take(const can_frame& frame);
    std::int64_t left_total() const { return left_.total(); }
    std::int64_t right_total() const { return right_.total(); }
    const CanStats& stats() const { return stats_; }

    static constexpr int kMaxFramesPerDrain = 256;

private:
    Sys& sys_;
    int fd_ = -1;
    CanEncoderConfig config_;
    WheelCount left_{CanCounterField{}}, right_{CanCounterField{}};
    WheelOdometry odometry_;
    CanStats stats_;
    std::string error_;
};

}  // namespace ratslam::drivers
