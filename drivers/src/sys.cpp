#include "ratslam_drivers/sys.hpp"

#include <fcntl.h>
#include <sys/ioctl.h>
#include <sys/mman.h>
#include <sys/timerfd.h>
#include <unistd.h>

#include <cerrno>
#include <cstring>

namespace ratslam::drivers {

namespace {

int result(long value) { return value < 0 ? -errno : static_cast<int>(value); }
ssize_t result_size(ssize_t value) { return value < 0 ? -errno : value; }

class RealSys final : public Sys {
public:
    int open(const char* path, int flags) override {
        int fd;
        do fd = ::open(path, flags | O_CLOEXEC);
        while (fd < 0 && errno == EINTR);
        return result(fd);
    }
    // close() is not retried: Linux releases the fd even when it reports EINTR.
    int close(int fd) override { return result(::close(fd)); }
    int ioctl(int fd, unsigned long request, void* arg) override {
        int r;
        do r = ::ioctl(fd, request, arg);
        while (r < 0 && errno == EINTR);
        return result(r);
    }
    int mmap(std::size_t length, int prot, int flags, int fd, off_t offset,
             void** addr) override {
        void* p = ::mmap(nullptr, length, prot, flags, fd, offset);
        if (p == MAP_FAILED) return -errno;
        *addr = p;
        return 0;
    }
    int munmap(void* addr, std::size_t length) override { return result(::munmap(addr, length)); }
    int poll(pollfd* fds, nfds_t count, int timeout_ms) override {
        return result(::poll(fds, count, timeout_ms));
    }
    ssize_t read(int fd, void* buf, std::size_t count) override {
        ssize_t n;
        do n = ::read(fd, buf, count);
        while (n < 0 && errno == EINTR);
        return result_size(n);
    }
    ssize_t write(int fd, const void* buf, std::size_t count) override {
        ssize_t n;
        do n = ::write(fd, buf, count);
        while (n < 0 && errno == EINTR);
        return result_size(n);
    }
    int socket(int domain, int type, int protocol) override {
        return result(::socket(domain, type | SOCK_CLOEXEC, protocol));
    }
    int bind(int fd, const sockaddr* addr, socklen_t length) override {
        return result(::bind(fd, addr, length));
    }
    int setsockopt(int fd, int level, int name, const void* value, socklen_t length) override {
        return result(::setsockopt(fd, level, name, value, length));
    }
    int timerfd_create() override {
        return result(::timerfd_create(CLOCK_MONOTONIC, TFD_NONBLOCK | TFD_CLOEXEC));
    }
    int timerfd_arm(int fd, std::int64_t delay_ns) override {
        itimerspec spec{};
        // A zero it_value would disarm the timer; one nanosecond fires at once.
        if (delay_ns < 1) delay_ns = 1;
        spec.it_value.tv_sec = static_cast<time_t>(delay_ns / 1000000000);
        spec.it_value.tv_nsec = static_cast<long>(delay_ns % 1000000000);
        return result(::timerfd_settime(fd, 0, &spec, nullptr));
    }
};

}  // namespace

Sys& real_sys() {
    static RealSys sys;
    return sys;
}

const char* errno_text(int negative_errno) { return std::strerror(-negative_errno); }

}  // namespace ratslam::drivers
