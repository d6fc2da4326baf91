// A robot for the daemon's frame loop in tests: scripted camera frames, and a
// Sys that plays a CAN bus (a motor controller reporting both wheels'
// running counters in one frame) and a QMC5883L compass on /dev/i2c-1; or
// GPIO edge events for the quadrature backend. Fixed buffers only, so the
// no-allocation test can run it with the counter on.
#pragma once

#include <linux/can.h>
#include <linux/i2c-dev.h>
#include <net/if.h>
#include <sys/ioctl.h>

#include <array>
#include <cmath>
#include <cstdint>
#include <cstring>
#include <string>

#include "drivers/fake_sys.hpp"
#include "ratslam_drivers/encoders.hpp"
#include "ratslam_drivers/source.hpp"

namespace ratslam::daemon_test {

// `count` frames of 64x48, 0.1 s apart, unpaced (poll_fd -1), each a different pattern.
class ScriptedFrames final : public drivers::FrameSource {
public:
    explicit ScriptedFrames(int count) : count_(count) {}
    int poll_fd() const override { return -1; }
    int width() const override { return 64; }
    int height() const override { return 48; }
    drivers::ReadResult read(drivers::GreyFrame& out) override {
        if (next_ >= count_) return drivers::ReadResult::kEnd;
        // A texture that moves with the frame number and repeats every 40 frames.
        const unsigned phase = static_cast<unsigned>(next_ % 40);
        for (int y = 0; y < 48; ++y)
            for (int x = 0; x < 64; ++x) {
                unsigned v = static_cast<unsigned>(x) * 2654435761u ^ static_cast<unsigned>(y) * 40503u ^ phase * 2246822519u;
                v ^= v >> 13;
                out.pixels[static_cast<std::size_t>(y * 64 + x)] = static_cast<std::uint8_t>(40 + (v * 97u >> 24) % 170);
            }
        out.t = next_ * 0.1;
        out.sequence = static_cast<std::uint32_t>(next_++);
        return drivers::ReadResult::kFrame;
    }
    const std::string& last_error() const override { return error_; }

private:
    int count_;
    int next_ = 0;
    std::string error_;
};

// The CAN socket and the I2C bus of one robot.
class FakeRobotSys final : public drivers::testing::FakeSys {
public:
    static constexpr int kCanFd = 40;
    static constexpr std::uint32_t kCanId = 0x201;  // left counter at byte 0, right at byte 4, int32 LE

    FakeRobotSys() {
        qmc_[0x0D] = 0xFF;  // chip id
        set_heading(0.0);
    }

    // The controller reports its running counters (one CAN frame).
    void report_counts(std::int32_t left, std::int32_t right) {
        can_frame f{};
        f.can_id = kCanId;
        f.len = 8;
        std::memcpy(f.data, &left, 4);  // little-endian hosts only, as the tests run
        std::memcpy(f.data + 4, &right, 4);
        ring_[tail_++ % ring_.size()] = f;
    }
    // The field the compass measures when the robot's heading is `h` (rad,
    // counter-clockwise): heading = atan2(-y, x) (compass.hpp).
    void set_heading(double h) {
        const auto x = static_cast<std::int16_t>(std::lround(3000.0 * std::cos(h)));
        const auto y = static_cast<std::int16_t>(std::lround(-3000.0 * std::sin(h)));
        const std::int16_t v[3] = {x, y, 0};
        for (int i = 0; i < 3; ++i) std::memcpy(&qmc_[static_cast<std::size_t>(2 * i)], &v[i], 2);
        qmc_[6] = 0x01;  // data ready
    }
    // The next readings find no new data (the chip not ready).
    void hold_compass() { qmc_[6] = 0x00; }
    std::uint64_t compass_reads = 0;

    int socket(int, int, int) override { return kCanFd; }
    int bind(int, const sockaddr*, socklen_t) override { return 0; }
    int setsockopt(int, int, int, const void*, socklen_t) override { return 0; }
    int ioctl(int, unsigned long request, void* arg) override {
        if (request == SIOCGIFINDEX) {
            static_cast<ifreq*>(arg)->ifr_ifindex = 7;
            return 0;
        }
        if (request == I2C_SLAVE) {
            address_ = static_cast<std::uint8_t>(reinterpret_cast<std::uintptr_t>(arg));
            return 0;
        }
        return -ENOTTY;
    }

protected:
    int open_device(const char* path) override {
        if (std::strcmp(path, "/dev/i2c-1") != 0) return -ENOENT;
        i2c_fd_ = new_fd();
        return i2c_fd_;
    }
    ssize_t read_device(int fd, void* buf, std::size_t count) override {
        if (fd == kCanFd) {
            if (head_ == tail_) return -EAGAIN;
            std::memcpy(buf, &ring_[head_++ % ring_.size()], sizeof(can_frame));
            return static_cast<ssize_t>(sizeof(can_frame));
        }
        if (fd != i2c_fd_ || address_ != 0x0D) return -ENXIO;
        if (pointer_ == 0) ++compass_reads;
        auto* b = static_cast<std::uint8_t*>(buf);
        for (std::size_t i = 0; i < count; ++i) b[i] = qmc_[pointer_++];
        return static_cast<ssize_t>(count);
    }
    ssize_t write_device(int fd, const void* buf, std::size_t count) override {
        if (fd != i2c_fd_ || address_ != 0x0D) return -ENXIO;
        const auto* b = static_cast<const std::uint8_t*>(buf);
        pointer_ = b[0];
        for (std::size_t i = 1; i < count; ++i) {
            if (pointer_ > 6 && pointer_ != 0x0D) qmc_[pointer_] = b[i];  // configuration only
            ++pointer_;
        }
        return static_cast<ssize_t>(count);
    }

private:
    std::array<can_frame, 64> ring_{};
    std::size_t head_ = 0, tail_ = 0;
    std::array<std::uint8_t, 256> qmc_{};
    std::uint8_t address_ = 0, pointer_ = 0;
    int i2c_fd_ = -1;
};

// GPIO edge events of both wheels' quadrature encoders, queued per frame.
class FakeEdges final : public drivers::EdgeEventSource {
public:
    // `steps` quadrature steps of a wheel (negative: backwards).
    void turn(bool right, int steps) {
        bool* level = right ? right_ : left_;
        int& phase = right ? right_phase_ : left_phase_;
        for (int i = 0; i < (steps < 0 ? -steps : steps); ++i) {
            // Forwards: A changes on even phases, B on odd (00 -> 10 -> 11 -> 01); backwards the reverse.
            const bool on_a = steps > 0 ? phase % 2 == 0 : phase % 2 != 0;
            level[on_a ? 0 : 1] = !level[on_a ? 0 : 1];
            phase = (phase + (steps > 0 ? 1 : 3)) % 4;
            const auto line = static_cast<std::uint8_t>((right ? drivers::kRightA : drivers::kLeftA) + (on_a ? 0 : 1));
            events_[tail_++ % events_.size()] = {t_ns_++, line, level[on_a ? 0 : 1]};
        }
    }
    int poll_fd() const override { return -1; }
    int read_events(drivers::EdgeEvent* out, int max) override {
        int n = 0;
        while (n < max && head_ != tail_) out[n++] = events_[head_++ % events_.size()];
        return n;
    }
    bool initial_level(drivers::EncoderLine) const override { return false; }
    const std::string& last_error() const override { return error_; }

private:
    std::array<drivers::EdgeEvent, 4096> events_{};
    std::size_t head_ = 0, tail_ = 0;
    bool left_[2] = {false, false}, right_[2] = {false, false};
    int left_phase_ = 0, right_phase_ = 0;
    std::int64_t t_ns_ = 0;
    std::string error_;
};

}  // namespace ratslam::daemon_test
