// A V4L2 capture device played at the ioctl boundary: the format negotiation,
// REQBUFS/QUERYBUF/mmap of real memory, the queue of buffers (a buffer queued
// twice, or dequeued before STREAMON, is refused as the kernel would), frames
// delivered by the test into the first queued buffer, and an unplug after which
// every call on the old descriptor fails with ENODEV.
#pragma once

#include <linux/videodev2.h>

#include <array>
#include <set>

#include "fake_sys.hpp"

namespace ratslam::drivers::testing {

// A fixed ring of buffer indices (a std::deque would allocate now and then,
// which the allocation test would blame on the camera).
class IndexFifo {
public:
    void push_back(std::uint32_t v) { slots_[(head_ + size_++) % slots_.size()] = v; }
    void pop_front() {
        head_ = (head_ + 1) % slots_.size();
        --size_;
    }
    std::uint32_t front() const { return slots_[head_]; }
    bool empty() const { return size_ == 0; }
    std::size_t size() const { return size_; }
    void clear() { head_ = size_ = 0; }

private:
    std::array<std::uint32_t, 64> slots_{};
    std::size_t head_ = 0, size_ = 0;
};

class FakeV4l2 : public FakeSys {
public:
    std::string path = "/dev/v4l/by-id/usb-Fake_Cam-video-index0";
    std::set<std::uint32_t> offered = {V4L2_PIX_FMT_GREY, V4L2_PIX_FMT_YUYV, V4L2_PIX_FMT_MJPEG};
    std::uint32_t line_padding = 0;  // extra bytes at the end of each row
    std::uint32_t max_buffers = 8;
    bool present = true;

    enum class State { kIdle, kQueued, kDone, kDequeued };
    struct Buffer {
        std::vector<std::uint8_t> memory;
        State state = State::kIdle;
        std::uint32_t bytesused = 0, sequence = 0, flags = 0;
        bool mapped = false;
    };
    std::vector<Buffer> buffers;
    IndexFifo queued, done;  // buffer indices in FIFO order
    bool streaming = false;
    int device_fd = -1;  // the descriptor of the current plug-in
    int mapped_count = 0;

    // Fills the oldest queued buffer; false when the application holds them
    // all (a real driver would then drop the frame).
    bool deliver(const std::vector<std::uint8_t>& payload, std::uint32_t sequence,
                 bool error_flag = false) {
        if (queued.empty()) return false;
        const std::uint32_t i = queued.front();
        queued.pop_front();
        Buffer& b = buffers[i];
        std::memcpy(b.memory.data(), payload.data(), std::min(payload.size(), b.memory.size()));
        b.bytesused = static_cast<std::uint32_t>(std::min(payload.size(), b.memory.size()));
        b.sequence = sequence;
        b.flags = error_flag ? V4L2_BUF_FLAG_ERROR : 0;
        b.state = State::kDone;
        done.push_back(i);
        return true;
    }
    void unplug() {
        present = false;
        device_fd = -1;  // the old descriptor now refers to a device that is gone
    }
    void replug() { present = true; }

    std::uint32_t pixelformat = 0, width = 0, height = 0, bytesperline = 0, sizeimage = 0;

    int ioctl(int fd, unsigned long request, void* arg) override {
        note(name(request));
        if (fd != device_fd || !present) return -ENODEV;
        switch (request) {
            case VIDIOC_QUERYCAP: return querycap(static_cast<v4l2_capability*>(arg));
            case VIDIOC_S_FMT: return s_fmt(static_cast<v4l2_format*>(arg));
            case VIDIOC_G_FMT: return g_fmt(static_cast<v4l2_format*>(arg));
            case VIDIOC_REQBUFS: return reqbufs(static_cast<v4l2_requestbuffers*>(arg));
            case VIDIOC_QUERYBUF: return querybuf(static_cast<v4l2_buffer*>(arg));
            case VIDIOC_QBUF: return qbuf(static_cast<v4l2_buffer*>(arg));
            case VIDIOC_DQBUF: return dqbuf(static_cast<v4l2_buffer*>(arg));
            case VIDIOC_STREAMON: streaming = true; return 0;
            case VIDIOC_STREAMOFF: streaming = false; return 0;
            default: return -ENOTTY;
        }
    }
    int mmap(std::size_t length, int, int, int fd, off_t offset, void** addr) override {
        note("mmap");
        if (fd != device_fd || !present) return -ENODEV;
        const auto i = static_cast<std::size_t>(offset) / kOffsetStep;
        if (i >= buffers.size() || length != buffers[i].memory.size()) return -EINVAL;
        buffers[i].mapped = true;
        ++mapped_count;
        *addr = buffers[i].memory.data();
        return 0;
    }
    int munmap(void*, std::size_t) override {
        note("munmap");
        --mapped_count;
        return 0;
    }

protected:
    int open_device(const char* p) override {
        if (!present || path != p) return -ENOENT;
        device_fd = new_fd();
        buffers.clear();
        queued.clear();
        done.clear();
        streaming = false;
        return device_fd;
    }
    bool readable(int fd) const override { return fd == device_fd && !done.empty(); }

private:
    static constexpr std::size_t kOffsetStep = 0x10000;

    static std::string name(unsigned long request) {
        switch (request) {
            case VIDIOC_QUERYCAP: return "QUERYCAP";
            case VIDIOC_S_FMT: return "S_FMT";
            case VIDIOC_G_FMT: return "G_FMT";
            case VIDIOC_REQBUFS: return "REQBUFS";
            case VIDIOC_QUERYBUF: return "QUERYBUF";
            case VIDIOC_QBUF: return "QBUF";
            case VIDIOC_DQBUF: return "DQBUF";
            case VIDIOC_STREAMON: return "STREAMON";
            case VIDIOC_STREAMOFF: return "STREAMOFF";
            default: return "ioctl?";
        }
    }
    int querycap(v4l2_capability* cap) {
        *cap = {};
        cap->capabilities = V4L2_CAP_VIDEO_CAPTURE | V4L2_CAP_STREAMING | V4L2_CAP_DEVICE_CAPS;
        cap->device_caps = V4L2_CAP_VIDEO_CAPTURE | V4L2_CAP_STREAMING;
        return 0;
    }
    int s_fmt(v4l2_format* f) {
        if (f->type != V4L2_BUF_TYPE_VIDEO_CAPTURE) return -EINVAL;
        // Like a driver: keep an offered format, else fall back to one it has.
        pixelformat = offered.count(f->fmt.pix.pixelformat) ? f->fmt.pix.pixelformat : *offered.begin();
        width = f->fmt.pix.width;
        height = f->fmt.pix.height;
        const std::uint32_t bpp = pixelformat == V4L2_PIX_FMT_YUYV ? 2 : 1;
        bytesperline = pixelformat == V4L2_PIX_FMT_MJPEG ? 0 : width * bpp + line_padding;
        sizeimage = pixelformat == V4L2_PIX_FMT_MJPEG ? width * height * 2 : bytesperline * height;
        return g_fmt(f);
    }
    int g_fmt(v4l2_format* f) {
        f->fmt.pix.pixelformat = pixelformat;
        f->fmt.pix.width = width;
        f->fmt.pix.height = height;
        f->fmt.pix.bytesperline = bytesperline;
        f->fmt.pix.sizeimage = sizeimage;
        return 0;
    }
    int reqbufs(v4l2_requestbuffers* r) {
        if (r->memory != V4L2_MEMORY_MMAP || streaming) return -EINVAL;
        r->count = std::min(r->count, max_buffers);
        buffers.assign(r->count, Buffer{});
        for (auto& b : buffers) b.memory.assign(sizeimage, 0);
        return 0;
    }
    int querybuf(v4l2_buffer* b) {
        if (b->index >= buffers.size()) return -EINVAL;
        b->length = static_cast<std::uint32_t>(buffers[b->index].memory.size());
        b->m.offset = static_cast<std::uint32_t>(b->index * kOffsetStep);
        return 0;
    }
    int qbuf(v4l2_buffer* b) {
        if (b->index >= buffers.size() || !buffers[b->index].mapped) return -EINVAL;
        Buffer& buf = buffers[b->index];
        if (buf.state == State::kQueued || buf.state == State::kDone) return -EINVAL;
        buf.state = State::kQueued;
        queued.push_back(b->index);
        return 0;
    }
    int dqbuf(v4l2_buffer* b) {
        if (!streaming) return -EINVAL;
        if (done.empty()) return -EAGAIN;
        const std::uint32_t i = done.front();
        done.pop_front();
        Buffer& buf = buffers[i];
        buf.state = State::kDequeued;
        b->index = i;
        b->bytesused = buf.bytesused;
        b->sequence = buf.sequence;
        b->flags = buf.flags;
        b->timestamp.tv_sec = 100 + buf.sequence;
        b->timestamp.tv_usec = 250000;
        return 0;
    }
};

}  // namespace ratslam::drivers::testing
