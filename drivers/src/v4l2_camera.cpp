#include "ratslam_drivers/v4l2_camera.hpp"

#include <fcntl.h>
#include <linux/videodev2.h>
#include <sys/mman.h>

#include <algorithm>
#include <cerrno>
#include <cstdio>
#include <cstring>

#ifdef RATSLAM_HAVE_TURBOJPEG
#include <turbojpeg.h>
#endif

#include "error_text.hpp"

namespace ratslam::drivers {

namespace {

constexpr std::uint32_t kCaptureType = V4L2_BUF_TYPE_VIDEO_CAPTURE;

double seconds(const timeval& tv) {
    return static_cast<double>(tv.tv_sec) + static_cast<double>(tv.tv_usec) * 1e-6;
}

}  // namespace

bool parse_pixel_format(const std::string& name, PixelFormat& out) {
    if (name == "GREY") out = PixelFormat::kGrey;
    else if (name == "YUYV") out = PixelFormat::kYuyv;
    else if (name == "MJPG" || name == "MJPEG") out = PixelFormat::kMjpeg;
    else return false;
    return true;
}

const char* pixel_format_name(PixelFormat format) {
    switch (format) {
        case PixelFormat::kGrey: return "GREY";
        case PixelFormat::kYuyv: return "YUYV";
        case PixelFormat::kMjpeg: return "MJPG";
    }
    return "?";
}

std::uint32_t pixel_format_fourcc(PixelFormat format) {
    switch (format) {
        case PixelFormat::kGrey: return V4L2_PIX_FMT_GREY;
        case PixelFormat::kYuyv: return V4L2_PIX_FMT_YUYV;
        case PixelFormat::kMjpeg: return V4L2_PIX_FMT_MJPEG;
    }
    return 0;
}

// The libjpeg-turbo handle, created at open so that decoding a frame does not
// create one. (libjpeg's own per-image working memory is its allocator's business.)
struct V4l2Camera::Decoder {
#ifdef RATSLAM_HAVE_TURBOJPEG
    tjhandle handle = tjInitDecompress();
    ~Decoder() {
        if (handle) tjDestroy(handle);
    }
#endif
    Decoder() = default;
    Decoder(const Decoder&) = delete;
    Decoder& operator=(const Decoder&) = delete;
};

V4l2Camera::V4l2Camera(Sys& sys, V4l2Config config) : sys_(sys), config_(std::move(config)) {
    // Error texts are written in place later; this capacity keeps that from allocating.
    error_.reserve(512);
}

V4l2Camera::~V4l2Camera() {
    close();
    if (timer_fd_ >= 0) sys_.close(timer_fd_);
}

std::string V4l2Camera::fail(const char* step, int negative_errno) const {
    return config_.device + ": " + step + ": " + errno_text(negative_errno);
}

bool V4l2Camera::open(std::string& error) {
    close();
    if (config_.width <= 0 || config_.height <= 0) {
        error = config_.device + ": the configured size " + std::to_string(config_.width) + "x" +
                std::to_string(config_.height) + " is not positive";
        return false;
    }
    if (config_.format == PixelFormat::kMjpeg) {
#ifdef RATSLAM_HAVE_TURBOJPEG
        decoder_ = std::make_unique<Decoder>();
        if (!decoder_->handle) {
            error = config_.device + ": libjpeg-turbo: " + tjGetErrorStr();
            return false;
        }
#else
        error = config_.device + ": MJPG needs libjpeg-turbo, which this build was made without";
        return false;
#endif
    }
    if (timer_fd_ < 0) {
        timer_fd_ = sys_.timerfd_create();
        if (timer_fd_ < 0) {
            error = fail("timerfd_create", timer_fd_);
            timer_fd_ = -1;
            return false;
        }
    }
    width_ = height_ = 0;  // the first successful negotiation fixes the size
    if (!start_streaming(error)) return false;
    error_.clear();
    return true;
}

bool V4l2Camera::start_streaming(std::string& error) {
    fd_ = sys_.open(config_.device.c_str(), O_RDWR | O_NONBLOCK);
    if (fd_ < 0) {
        error = fail("open", fd_);
        fd_ = -1;
        return false;
    }
    v4l2_capability cap{};
    int r = sys_.ioctl(fd_, VIDIOC_QUERYCAP, &cap);
    if (r < 0) {
        error = fail("VIDIOC_QUERYCAP (not a V4L2 device?)", r);
        release();
        return false;
    }
    const std::uint32_t caps = (cap.capabilities & V4L2_CAP_DEVICE_CAPS) ? cap.device_caps
                                                                         : cap.capabilities;
    if (!(caps & V4L2_CAP_VIDEO_CAPTURE) || !(caps & V4L2_CAP_STREAMING)) {
        error = config_.device + ": not a video capture device with streaming I/O";
        release();
        return false;
    }
    if (!negotiate_format(error) || !map_buffers(error)) {
        release();
        return false;
    }
    int type = kCaptureType;
    r = sys_.ioctl(fd_, VIDIOC_STREAMON, &type);
    if (r < 0) {
        error = fail("VIDIOC_STREAMON", r);
        release();
        return false;
    }
    streaming_ = true;
    have_sequence_ = false;  // the driver's counter restarts with the stream
    return true;
}

bool V4l2Camera::negotiate_format(std::string& error) {
    v4l2_format fmt{};
    fmt.type = kCaptureType;
    fmt.fmt.pix.width = static_cast<std::uint32_t>(config_.width);
    fmt.fmt.pix.height = static_cast<std::uint32_t>(config_.height);
    fmt.fmt.pix.pixelformat = pixel_format_fourcc(config_.format);
    fmt.fmt.pix.field = V4L2_FIELD_NONE;
    int r = sys_.ioctl(fd_, VIDIOC_S_FMT, &fmt);
    if (r < 0) {
        error = fail("VIDIOC_S_FMT", r);
        return false;
    }
    // The driver answers with the nearest format it has; read back what is in force.
    r = sys_.ioctl(fd_, VIDIOC_G_FMT, &fmt);
    if (r < 0) {
        error = fail("VIDIOC_G_FMT", r);
        return false;
    }
    if (fmt.fmt.pix.pixelformat != pixel_format_fourcc(config_.format)) {
        error = config_.device + ": VIDIOC_S_FMT: the device does not offer " +
                pixel_format_name(config_.format);
        return false;
    }
    const int w = static_cast<int>(fmt.fmt.pix.width), h = static_cast<int>(fmt.fmt.pix.height);
    if (width_ != 0 && (w != width_ || h != height_)) {
        error = config_.device + ": reopened with " + std::to_string(w) + "x" +
                std::to_string(h) + " instead of " + std::to_string(width_) + "x" +
                std::to_string(height_);
        return false;
    }
    const std::uint32_t min_line = static_cast<std::uint32_t>(w) *
                                   (config_.format == PixelFormat::kYuyv ? 2u : 1u);
    if (w <= 0 || h <= 0 ||
        (config_.format != PixelFormat::kMjpeg && fmt.fmt.pix.bytesperline < min_line)) {
        error = config_.device + ": VIDIOC_G_FMT: implausible format " + std::to_string(w) + "x" +
                std::to_string(h) + ", " + std::to_string(fmt.fmt.pix.bytesperline) +
                " bytes per line";
        return false;
    }
    width_ = w;
    height_ = h;
    bytes_per_line_ = fmt.fmt.pix.bytesperline;
    return true;
}

bool V4l2Camera::map_buffers(std::string& error) {
    v4l2_requestbuffers req{};
    req.count = static_cast<std::uint32_t>(std::clamp(config_.buffers, 2, int(kMaxBuffers)));
    req.type = kCaptureType;
    req.memory = V4L2_MEMORY_MMAP;
    int r = sys_.ioctl(fd_, VIDIOC_REQBUFS, &req);
    if (r < 0) {
        error = fail("VIDIOC_REQBUFS", r);
        return false;
    }
    if (req.count < 2 || req.count > kMaxBuffers) {
        error = config_.device + ": VIDIOC_REQBUFS granted " + std::to_string(req.count) +
                " buffers (2 to " + std::to_string(kMaxBuffers) + " are usable)";
        return false;
    }
    buffer_count_ = req.count;
    for (std::uint32_t i = 0; i < buffer_count_; ++i) {
        v4l2_buffer buf{};
        buf.type = kCaptureType;
        buf.memory = V4L2_MEMORY_MMAP;
        buf.index = i;
        r = sys_.ioctl(fd_, VIDIOC_QUERYBUF, &buf);
        if (r < 0) {
            error = fail("VIDIOC_QUERYBUF", r);
            return false;
        }
        void* start = nullptr;
        r = sys_.mmap(buf.length, PROT_READ | PROT_WRITE, MAP_SHARED, fd_,
                      static_cast<off_t>(buf.m.offset), &start);
        if (r < 0) {
            error = fail("mmap", r);
            return false;
        }
        buffers_[i] = {start, buf.length};
        r = sys_.ioctl(fd_, VIDIOC_QBUF, &buf);
        if (r < 0) {
            error = fail("VIDIOC_QBUF", r);
            return false;
        }
    }
    return true;
}

void V4l2Camera::release() {
    if (fd_ >= 0 && streaming_) {
        int type = kCaptureType;
        sys_.ioctl(fd_, VIDIOC_STREAMOFF, &type);  // fails harmlessly on a device that is gone
    }
    streaming_ = false;
    for (std::uint32_t i = 0; i < kMaxBuffers; ++i) {
        if (buffers_[i].start) sys_.munmap(buffers_[i].start, buffers_[i].length);
        buffers_[i] = {};
    }
    buffer_count_ = 0;
    if (fd_ >= 0) sys_.close(fd_);
    fd_ = -1;
}

void V4l2Camera::close() {
    release();
    backoff_ms_ = 0;
    stats_.next_retry_ms = 0;
}

int V4l2Camera::poll_fd() const { return fd_ >= 0 ? fd_ : timer_fd_; }

void V4l2Camera::arm_retry() {
    stats_.next_retry_ms = backoff_ms_;
    sys_.timerfd_arm(timer_fd_, backoff_ms_ * 1000000);
}

ReadResult V4l2Camera::lose_device() {
    ++stats_.disconnects;
    release();
    backoff_ms_ = std::max(1, config_.reconnect_min_ms);
    arm_retry();
    detail::format_into(error_, "%s: device gone, reopening",
                  config_.device.c_str());
    return ReadResult::kDisconnected;
}

ReadResult V4l2Camera::try_reconnect() {
    std::uint64_t expirations = 0;
    const ssize_t n = sys_.read(timer_fd_, &expirations, sizeof expirations);
    if (n == -EAGAIN) return ReadResult::kNone;  // the back-off has not run out yet
    // Reopening is set-up work: it may allocate, like open() (it happens only after an unplug).
    std::string error;
    if (start_streaming(error)) {
        ++stats_.reconnects;
        backoff_ms_ = 0;
        stats_.next_retry_ms = 0;
        error_.clear();
        return ReadResult::kNone;
    }
    ++stats_.failed_reopens;
    backoff_ms_ = std::min<std::int64_t>(backoff_ms_ * 2, std::max(1, config_.reconnect_max_ms));
    arm_retry();
    detail::format_into(error_, "%s", error.c_str());
    return ReadResult::kDisconnected;
}

void V4l2Camera::count_sequence(std::uint32_t sequence) {
    // Unsigned subtraction: the 32-bit counter may wrap.
    if (have_sequence_) stats_.dropped += static_cast<std::uint32_t>(sequence - last_sequence_ - 1);
    have_sequence_ = true;
    last_sequence_ = sequence;
}

bool V4l2Camera::convert(const std::uint8_t* data, std::size_t bytes, GreyFrame& out) {
    const std::size_t w = static_cast<std::size_t>(width_), h = static_cast<std::size_t>(height_);
    if (config_.format == PixelFormat::kMjpeg) {
#ifdef RATSLAM_HAVE_TURBOJPEG
        int jw = 0, jh = 0, subsampling = 0, colorspace = 0;
        auto* src = const_cast<unsigned char*>(data);  // turbojpeg 2.1's API is not const-correct
        const auto size = static_cast<unsigned long>(bytes);
        if (tjDecompressHeader3(decoder_->handle, src, size, &jw, &jh, &subsampling, &colorspace) != 0 ||
            jw != width_ || jh != height_)
            return false;
        // A warning (e.g. extraneous bytes) still leaves a whole decoded image.
        return tjDecompress2(decoder_->handle, src, size, out.pixels.data(), width_, width_,
                             height_, TJPF_GRAY, 0) == 0 ||
               tjGetErrorCode(decoder_->handle) == TJERR_WARNING;
#else
        return false;
#endif
    }
    if (bytes < static_cast<std::size_t>(bytes_per_line_) * (h - 1) +
                    w * (config_.format == PixelFormat::kYuyv ? 2 : 1))
        return false;
    for (std::size_t y = 0; y < h; ++y) {
        const std::uint8_t* row = data + y * bytes_per_line_;
        std::uint8_t* dst = out.pixels.data() + y * w;
        if (config_.format == PixelFormat::kGrey) {
            std::memcpy(dst, row, w);
        } else {
            // YUYV packs Y0 U Y1 V: the luma of pixel x is byte 2x.
            for (std::size_t x = 0; x < w; ++x) dst[x] = row[2 * x];
        }
    }
    return true;
}

ReadResult V4l2Camera::read(GreyFrame& out) {
    if (fd_ < 0) return timer_fd_ >= 0 && width_ > 0 ? try_reconnect() : ReadResult::kError;
    if (out.width != width_ || out.height != height_ ||
        out.pixels.size() != static_cast<std::size_t>(width_) * static_cast<std::size_t>(height_))
        return ReadResult::kError;  // a caller bug: the frame was not allocated to this size
    v4l2_buffer buf{};
    buf.type = kCaptureType;
    buf.memory = V4L2_MEMORY_MMAP;
    int r = sys_.ioctl(fd_, VIDIOC_DQBUF, &buf);
    if (r == -EAGAIN) return ReadResult::kNone;
    if (r == -ENODEV) return lose_device();
    if (r < 0 || buf.index >= buffer_count_) {
        detail::format_into(error_, "%s: VIDIOC_DQBUF: %s",
                      config_.device.c_str(), r < 0 ? errno_text(r) : "bad buffer index");
        return ReadResult::kError;
    }
    count_sequence(buf.sequence);
    const bool usable = !(buf.flags & V4L2_BUF_FLAG_ERROR) &&
                        convert(static_cast<const std::uint8_t*>(buffers_[buf.index].start),
                                std::min<std::size_t>(buf.bytesused, buffers_[buf.index].length),
                                out);
    // Hand the buffer straight back so the driver never runs out of them.
    r = sys_.ioctl(fd_, VIDIOC_QBUF, &buf);
    if (r == -ENODEV) return lose_device();
    if (r < 0) {
        detail::format_into(error_, "%s: VIDIOC_QBUF: %s",
                      config_.device.c_str(), errno_text(r));
        return ReadResult::kError;
    }
    if (!usable) {
        ++stats_.corrupt;
        return ReadResult::kNone;
    }
    ++stats_.frames;
    out.t = seconds(buf.timestamp);
    out.sequence = buf.sequence;
    return ReadResult::kFrame;
}

ReadResult V4l2Camera::read_within(GreyFrame& out, int timeout_ms) {
    pollfd p{poll_fd(), POLLIN, 0};
    if (p.fd < 0) return ReadResult::kError;
    const int r = sys_.poll(&p, 1, timeout_ms);
    if (r == 0) return ReadResult::kNone;
    // POLLERR too goes to read(): that is where DQBUF tells an unplug (ENODEV) apart.
    return read(out);
}

}  // namespace ratslam::drivers
