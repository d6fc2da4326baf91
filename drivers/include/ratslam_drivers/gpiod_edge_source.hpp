// Encoder edges from GPIO lines through libgpiod 1.6 (Debian bookworm's):
// each line requested for both edges (gpiod_line_request_both_edges_events),
// its event descriptor (gpiod_line_event_get_fd) made non-blocking and put in
// one epoll set, so the event loop polls a single descriptor.
//
// The v1 kernel interface that libgpiod 1.6 uses gives every line its own
// event queue; a drain reads all of them and sorts the events by their kernel
// timestamps, which restores the A/B interleaving the decoder needs.
#pragma once

#include <array>
#include <string>

#include "ratslam_drivers/encoders.hpp"

struct gpiod_chip;
struct gpiod_line;

namespace ratslam::drivers {

struct GpioEncoderConfig {
    std::string chip = "gpiochip0";  // name, number or /dev path (gpiod_chip_open_lookup)
    // Line offsets in EncoderLine order: left A, left B, right A, right B.
    std::array<unsigned, kEncoderLines> offsets = {17, 18, 22, 23};
    std::string consumer = "ratslamd";
};

class GpiodEdgeSource final : public EdgeEventSource {
public:
    GpiodEdgeSource() = default;
    ~GpiodEdgeSource() override;
    GpiodEdgeSource(const GpiodEdgeSource&) = delete;
    GpiodEdgeSource& operator=(const GpiodEdgeSource&) = delete;

    // Errors name the chip and the line, e.g. "gpiochip0 line 17: request: Device or resource busy".
    bool open(const GpioEncoderConfig& config, std::string& error);
    void close();

    int poll_fd() const override { return epoll_fd_; }
    int read_events(EdgeEvent* out, int max) override;
    bool initial_level(EncoderLine line) const override { return levels_[line]; }
    const std::string& last_error() const override { return error_; }

private:
    gpiod_chip* chip_ = nullptr;
    std::array<gpiod_line*, kEncoderLines> lines_{};
    std::array<int, kEncoderLines> fds_{-1, -1, -1, -1};
    std::array<bool, kEncoderLines> levels_{};
    int epoll_fd_ = -1;
    std::string error_;
};

}  // namespace ratslam::drivers
