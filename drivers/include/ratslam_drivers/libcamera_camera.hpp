// The Raspberry Pi camera through libcamera (optional: CMake option
// RATSLAM_LIBCAMERA, OFF by default; Debian's libcamera-dev 0.0.3).
//
// libcamera completes requests on its own thread; the completion handler
// only puts the request into a fixed ring and signals an eventfd, which is
// the descriptor the event loop polls. read() then copies the luma plane of a
// YUV420/NV12 frame (the grey image) into the caller's frame and queues the
// request again. An unplugged camera reads as kDisconnected; unlike the V4L2
// backend this one does not reopen by itself (the Pi camera is not hot-plugged).
#pragma once

#include <atomic>
#include <cstdint>
#include <memory>
#include <string>

#include "ratslam_drivers/source.hpp"
#include "ratslam_drivers/sys.hpp"

namespace libcamera {
class Camera;
class CameraManager;
class FrameBufferAllocator;
class Request;
class Stream;
}  // namespace libcamera

namespace ratslam::drivers {

struct LibcameraConfig {
    std::string camera_id;  // "" = the first camera libcamera lists
    int width = 640;
    int height = 480;
    int buffers = 4;
};

struct LibcameraStats {
    std::uint64_t frames = 0;
    std::uint64_t dropped = 0;  // gaps in the frames' sequence numbers
    std::uint64_t corrupt = 0;  // requests that completed with an error
};

class LibcameraCamera final : public FrameSource {
public:
    explicit LibcameraCamera(Sys& sys);
    ~LibcameraCamera() override;
    LibcameraCamera(const LibcameraCamera&) = delete;
    LibcameraCamera& operator=(const LibcameraCamera&) = delete;

    bool open(const LibcameraConfig& config, std::string& error);
    void close();

    int poll_fd() const override { return event_fd_; }
    int width() const override { return width_; }
    int height() const override { return height_; }
    ReadResult read(GreyFrame& out) override;
    const std::string& last_error() const override { return error_; }
    const LibcameraStats& stats() const { return stats_; }

private:
    struct Mapping {
        void* base = nullptr;
        std::size_t length = 0;
        const std::uint8_t* luma = nullptr;
    };
    static constexpr int kMaxRequests = 16;

    bool fail(const std::string& what, std::string& error);
    bool map_and_queue(std::string& error);
    void on_complete(libcamera::Request* request);
    void on_disconnect();

    Sys& sys_;
    std::unique_ptr<libcamera::CameraManager> manager_;
    std::shared_ptr<libcamera::Camera> camera_;
    std::unique_ptr<libcamera::FrameBufferAllocator> allocator_;
    libcamera::Stream* stream_ = nullptr;
    std::unique_ptr<libcamera::Request> requests_[kMaxRequests];
    Mapping mappings_[kMaxRequests];
    int request_count_ = 0;
    bool acquired_ = false, started_ = false;
    // Completed requests: written by libcamera's thread, read by read().
    libcamera::Request* ring_[kMaxRequests] = {};
    std::atomic<std::uint32_t> ring_head_{0}, ring_tail_{0};
    std::atomic<bool> disconnected_{false};
    int event_fd_ = -1;
    int width_ = 0, height_ = 0;
    unsigned stride_ = 0;
    bool have_sequence_ = false;
    std::uint32_t last_sequence_ = 0;
    LibcameraStats stats_;
    std::string error_;
};

}  // namespace ratslam::drivers
