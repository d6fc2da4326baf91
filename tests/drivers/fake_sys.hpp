// Fakes at the system-call boundary: a Sys that logs every call and plays a
// device. FakeSys itself gives out descriptors and a timerfd that fires only
// when the test says so; the subclasses play a V4L2 camera, an I2C chip and a
// CAN socket.
#pragma once

#include <cerrno>
#include <cstdint>
#include <cstring>
#include <map>
#include <string>
#include <vector>

#include "ratslam_drivers/sys.hpp"

namespace ratslam::drivers::testing {

class FakeSys : public Sys {
public:
    std::vector<std::string> log;       // one entry per call, e.g. "open /dev/video0"
    std::vector<std::int64_t> armed_ns;  // every timerfd_arm delay
    std::map<int, std::string> open_fds;  // descriptor -> what it is
    int timer_fd = -1;
    bool timer_fired = false;
    bool logging = true;  // off where a test counts the driver's own allocations

    void fire_timer() { timer_fired = true; }
    void note(std::string entry) {
        if (logging) log.push_back(std::move(entry));
    }
    std::size_t count(const std::string& entry) const {
        std::size_t n = 0;
        for (const auto& e : log) n += e == entry;
        return n;
    }

    int open(const char* path, int) override {
        note(std::string("open ") + path);
        const int r = open_device(path);
        if (r >= 0) open_fds[r] = path;
        return r;
    }
    int close(int fd) override {
        note(fd == timer_fd ? "close timer" : "close");
        return open_fds.erase(fd) ? 0 : -EBADF;
    }
    int ioctl(int, unsigned long, void*) override { return -ENOTTY; }
    int mmap(std::size_t, int, int, int, off_t, void**) override { return -ENODEV; }
    int munmap(void*, std::size_t) override { return -EINVAL; }
    int poll(pollfd* fds, nfds_t, int timeout_ms) override {
        note("poll " + std::to_string(timeout_ms));
        fds[0].revents = readable(fds[0].fd) ? POLLIN : 0;
        return fds[0].revents ? 1 : 0;
    }
    ssize_t read(int fd, void* buf, std::size_t count) override {
        if (fd == timer_fd) {
            note("read timer");
            if (!timer_fired) return -EAGAIN;
            timer_fired = false;
            const std::uint64_t one = 1;
            std::memcpy(buf, &one, sizeof one);
            return static_cast<ssize_t>(sizeof one);
        }
        return read_device(fd, buf, count);
    }
    ssize_t write(int fd, const void* buf, std::size_t count) override {
        return write_device(fd, buf, count);
    }
    int socket(int, int, int) override { return -EAFNOSUPPORT; }
    int bind(int, const sockaddr*, socklen_t) override { return -EINVAL; }
    int setsockopt(int, int, int, const void*, socklen_t) override { return -EINVAL; }
    int timerfd_create() override {
        note("timerfd_create");
        timer_fd = next_fd_++;
        open_fds[timer_fd] = "timer";
        return timer_fd;
    }
    int timerfd_arm(int, std::int64_t delay_ns) override {
        armed_ns.push_back(delay_ns);
        return 0;
    }

protected:
    int new_fd() { return next_fd_++; }
    virtual int open_device(const char*) { return -ENOENT; }
    virtual bool readable(int) const { return false; }
    virtual ssize_t read_device(int, void*, std::size_t) { return -EBADF; }
    virtual ssize_t write_device(int, const void*, std::size_t) { return -EBADF; }

private:
    int next_fd_ = 3;
};

}  // namespace ratslam::drivers::testing
