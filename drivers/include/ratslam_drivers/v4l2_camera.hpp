// V4L2 capture with memory-mapped streaming (kernel docs: "Streaming I/O
// (Memory Mapping)", Documentation/userspace-api/media/v4l/mmap.rst).
//
// Set-up: open, VIDIOC_QUERYCAP, VIDIOC_S_FMT, VIDIOC_G_FMT, VIDIOC_REQBUFS,
// then per buffer VIDIOC_QUERYBUF + mmap + VIDIOC_QBUF, then VIDIOC_STREAMON.
// Each read: VIDIOC_DQBUF (non-blocking), convert to grey, VIDIOC_QBUF the same
// buffer back. Gaps in the buffers' sequence numbers are counted as dropped
// frames. When the device goes away (ENODEV, e.g. a USB unplug) everything is
// released and the camera reopens its path with exponential back-off, timed by
// a timerfd so the event loop still has one descriptor to poll. Configure a
// /dev/v4l/by-id/... path so the same camera is found again after re-plugging.
#pragma once

#include <cstddef>
#include <cstdint>
#include <memory>
#include <string>

#include "ratslam_drivers/source.hpp"
#include "ratslam_drivers/sys.hpp"

namespace ratslam::drivers {

enum class PixelFormat { kGrey, kYuyv, kMjpeg };

// "GREY", "YUYV", "MJPG" (the fourcc names); false if unknown.
bool parse_pixel_format(const std::string& name, PixelFormat& out);
const char* pixel_format_name(PixelFormat format);
std::uint32_t pixel_format_fourcc(PixelFormat format);

struct V4l2Config {
    std::string device = "/dev/video0";  // or /dev/v4l/by-id/usb-...-video-index0
    int width = 640;
    int height = 480;
    PixelFormat format = PixelFormat::kYuyv;
    int buffers = 4;                  // asked of REQBUFS; at least 2 are needed
    int reconnect_min_ms = 100;       // first retry after an unplug
    int reconnect_max_ms = 5000;      // back-off doubles up to this
};

struct V4l2Stats {
    std::uint64_t frames = 0;      // frames delivered
    std::uint64_t dropped = 0;     // missing sequence numbers
    std::uint64_t corrupt = 0;     // buffers flagged V4L2_BUF_FLAG_ERROR or undecodable
    std::uint64_t disconnects = 0;
    std::uint64_t reconnects = 0;  // successful reopenings
    std::uint64_t failed_reopens = 0;
    std::int64_t next_retry_ms = 0;  // delay of the pending retry (0 when connected)
};

class V4l2Camera final : public FrameSource {
public:
    V4l2Camera(Sys& sys, V4l2Config config);
    ~V4l2Camera() override;
    V4l2Camera(const V4l2Camera&) = delete;
    V4l2Camera& operator=(const V4l2Camera&) = delete;

    // Opens and starts streaming. Errors name the device and the step, e.g.
    // "/dev/video0: VIDIOC_S_FMT: the device does not offer MJPG".
    bool open(std::string& error);
    // Stops streaming and releases the buffers and the descriptor.
    void close();

    int poll_fd() const override;
    int width() const override { return width_; }
    int height() const override { return height_; }
    ReadResult read(GreyFrame& out) override;
    const std::string& last_error() const override { return error_; }

    // poll() on poll_fd() for at most timeout_ms, then read(); kNone on a timeout.
    ReadResult read_within(GreyFrame& out, int timeout_ms);

    bool connected() const { return fd_ >= 0; }
    const V4l2Stats& stats() const { return stats_; }

private:
    struct Buffer {
        void* start = nullptr;
        std::size_t length = 0;
    };
    struct Decoder;

    bool start_streaming(std::string& error);
    bool negotiate_format(std::string& error);
    bool map_buffers(std::string& error);
    void release();
    ReadResult lose_device();
    ReadResult try_reconnect();
    void arm_retry();
    bool convert(const std::uint8_t* data, std::size_t bytes, GreyFrame& out);
    void count_sequence(std::uint32_t sequence);
    std::string fail(const char* step, int negative_errno) const;

    Sys& sys_;
    V4l2Config config_;
    int fd_ = -1;
    int timer_fd_ = -1;
    int width_ = 0;
    int height_ = 0;
    std::uint32_t bytes_per_line_ = 0;
    std::uint32_t buffer_count_ = 0;
    static constexpr std::size_t kMaxBuffers = 32;
    Buffer buffers_[kMaxBuffers];
    bool streaming_ = false;
    bool have_sequence_ = false;
    std::uint32_t last_sequence_ = 0;
    std::int64_t backoff_ms_ = 0;
    std::unique_ptr<Decoder> decoder_;  // MJPEG only
    V4l2Stats stats_;
    std::string error_;
};

}  // namespace ratslam::drivers
