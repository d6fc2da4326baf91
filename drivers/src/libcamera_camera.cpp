#include "ratslam_drivers/libcamera_camera.hpp"

#include <sys/eventfd.h>
#include <sys/mman.h>
#include <unistd.h>

#include <libcamera/libcamera.h>

#include <algorithm>
#include <cerrno>
#include <cstring>

#include "error_text.hpp"

namespace ratslam::drivers {

namespace {

// Formats whose first plane is the full-resolution luma, i.e. a grey image.
bool luma_first(const libcamera::PixelFormat& f) {
    return f == libcamera::formats::YUV420 || f == libcamera::formats::NV12 ||
           f == libcamera::formats::NV21 || f == libcamera::formats::YVU420;
}

}  // namespace

LibcameraCamera::LibcameraCamera(Sys& sys) : sys_(sys) { error_.reserve(256); }

LibcameraCamera::~LibcameraCamera() { close(); }

bool LibcameraCamera::fail(const std::string& what, std::string& error) {
    error = "libcamera: " + what;
    close();
    return false;
}

bool LibcameraCamera::open(const LibcameraConfig& config, std::string& error) {
    close();
    event_fd_ = ::eventfd(0, EFD_NONBLOCK | EFD_CLOEXEC | EFD_SEMAPHORE);  // one count per request
    if (event_fd_ < 0) return fail(std::string("eventfd: ") + std::strerror(errno), error);
    manager_ = std::make_unique<libcamera::CameraManager>();
    if (const int r = manager_->start(); r < 0) return fail(std::string("start: ") + errno_text(r), error);
    const auto cameras = manager_->cameras();
    camera_ = config.camera_id.empty() ? (cameras.empty() ? nullptr : cameras.front())
                                       : manager_->get(config.camera_id);
    if (!camera_)
        return fail(config.camera_id.empty() ? "no camera found"
                                             : "no camera '" + config.camera_id + "'", error);
    if (camera_->acquire() < 0) return fail(camera_->id() + ": in use by another process", error);
    acquired_ = true;
    auto generated = camera_->generateConfiguration({libcamera::StreamRole::Viewfinder});
    if (!generated || generated->empty()) return fail(camera_->id() + ": no viewfinder configuration", error);
    libcamera::StreamConfiguration& sc = generated->at(0);
    sc.pixelFormat = libcamera::formats::YUV420;
    sc.size = {static_cast<unsigned>(config.width), static_cast<unsigned>(config.height)};
    sc.bufferCount = static_cast<unsigned>(std::clamp(config.buffers, 2, kMaxRequests));
    if (generated->validate() == libcamera::CameraConfiguration::Invalid || !luma_first(sc.pixelFormat))
        return fail(camera_->id() + ": offers no YUV420/NV12 stream (got " + sc.toString() + ")", error);
    if (const int r = camera_->configure(generated.get()); r < 0)
        return fail(camera_->id() + ": configure " + sc.toString() + ": " + errno_text(r), error);
    stream_ = sc.stream();
    width_ = static_cast<int>(sc.size.width);
    height_ = static_cast<int>(sc.size.height);
    stride_ = sc.stride;
    if (!map_and_queue(error)) return false;
    camera_->requestCompleted.connect(this, &LibcameraCamera::on_complete);
    camera_->disconnected.connect(this, &LibcameraCamera::on_disconnect);
    if (const int r = camera_->start(); r < 0) return fail(camera_->id() + ": start: " + errno_text(r), error);
    started_ = true;
    for (int i = 0; i < request_count_; ++i)
        if (const int r = camera_->queueRequest(requests_[i].get()); r < 0)
            return fail(camera_->id() + ": queueRequest: " + errno_text(r), error);
    return true;
}

bool LibcameraCamera::map_and_queue(std::string& error) {
    allocator_ = std::make_unique<libcamera::FrameBufferAllocator>(camera_);
    if (allocator_->allocate(stream_) < 0) return fail(camera_->id() + ": cannot allocate buffers", error);
    const auto& buffers = allocator_->buffers(stream_);
    request_count_ = std::min<int>(static_cast<int>(buffers.size()), kMaxRequests);
    for (int i = 0; i < request_count_; ++i) {
        libcamera::FrameBuffer* buffer = buffers[static_cast<std::size_t>(i)].get();
        const libcamera::FrameBuffer::Plane& luma = buffer->planes()[0];
        // Map from the start of the dmabuf: the plane's offset need not be page aligned.
        Mapping& m = mappings_[i];
        m.length = luma.offset + luma.length;
        if (const int r = sys_.mmap(m.length, PROT_READ, MAP_SHARED, luma.fd.get(), 0, &m.base); r < 0)
            return fail(camera_->id() + ": mmap: " + errno_text(r), error);
        m.luma = static_cast<const std::uint8_t*>(m.base) + luma.offset;
        if (luma.length < static_cast<std::size_t>(stride_) * static_cast<std::size_t>(height_))
            return fail(camera_->id() + ": luma plane smaller than stride x height", error);
        requests_[i] = camera_->createRequest(static_cast<std::uint64_t>(i));
        if (!requests_[i] || requests_[i]->addBuffer(stream_, buffer) < 0)
            return fail(camera_->id() + ": cannot create a request", error);
    }
    return true;
}

void LibcameraCamera::close() {
    if (camera_) {
        if (started_) camera_->stop();  // waits for requests in flight, so none completes later
        camera_->requestCompleted.disconnect(this);
        camera_->disconnected.disconnect(this);
    }
    started_ = false;
    for (int i = 0; i < kMaxRequests; ++i) {
        if (mappings_[i].base) sys_.munmap(mappings_[i].base, mappings_[i].length);
        mappings_[i] = {};
        requests_[i].reset();
    }
    request_count_ = 0;
    allocator_.reset();
    if (camera_ && acquired_) camera_->release();
    acquired_ = false;
    camera_.reset();
    if (manager_) manager_->stop();
    manager_.reset();
    if (event_fd_ >= 0) ::close(event_fd_);
    event_fd_ = -1;
    ring_head_ = ring_tail_ = 0;
    disconnected_ = false;
    have_sequence_ = false;
}

// On libcamera's thread: no locks, no allocation; a single producer.
void LibcameraCamera::on_complete(libcamera::Request* request) {
    if (request->status() == libcamera::Request::RequestCancelled) return;
    const std::uint32_t head = ring_head_.load(std::memory_order_relaxed);
    ring_[head % kMaxRequests] = request;  // never full: at most request_count_ are in flight
    ring_head_.store(head + 1, std::memory_order_release);
    const std::uint64_t one = 1;
    [[maybe_unused]] const ssize_t n = ::write(event_fd_, &one, sizeof one);
}

void LibcameraCamera::on_disconnect() {
    disconnected_ = true;
    const std::uint64_t one = 1;
    [[maybe_unused]] const ssize_t n = ::write(event_fd_, &one, sizeof one);  // wake the loop
}

ReadResult LibcameraCamera::read(GreyFrame& out) {
    if (!camera_) return ReadResult::kError;
    if (disconnected_) {
        detail::format_into(error_, "libcamera: %s: disconnected", camera_->id().c_str());
        return ReadResult::kDisconnected;
    }
    if (out.width != width_ || out.height != height_) return ReadResult::kError;
    std::uint64_t count = 0;
    if (sys_.read(event_fd_, &count, sizeof count) == -EAGAIN) return ReadResult::kNone;
    const std::uint32_t tail = ring_tail_.load(std::memory_order_relaxed);
    if (tail == ring_head_.load(std::memory_order_acquire)) return ReadResult::kNone;
    libcamera::Request* request = ring_[tail % kMaxRequests];
    ring_tail_.store(tail + 1, std::memory_order_release);
    const auto index = static_cast<std::size_t>(request->cookie());
    const libcamera::FrameBuffer* buffer = request->findBuffer(stream_);
    const libcamera::FrameMetadata& meta = buffer->metadata();
    if (have_sequence_) stats_.dropped += static_cast<std::uint32_t>(meta.sequence - last_sequence_ - 1);
    have_sequence_ = true;
    last_sequence_ = meta.sequence;
    const bool ok = meta.status == libcamera::FrameMetadata::FrameSuccess;
    if (ok) {
        const std::size_t w = static_cast<std::size_t>(width_);
        for (std::size_t y = 0; y < static_cast<std::size_t>(height_); ++y)
            std::memcpy(out.pixels.data() + y * w, mappings_[index].luma + y * stride_, w);
        out.t = static_cast<double>(meta.timestamp) * 1e-9;
        out.sequence = meta.sequence;
    }
    request->reuse(libcamera::Request::ReuseBuffers);
    camera_->queueRequest(request);
    if (!ok) {
        ++stats_.corrupt;
        return ReadResult::kNone;
    }
    ++stats_.frames;
    return ReadResult::kFrame;
}

}  // namespace ratslam::drivers
