// The system-call seam of the drivers: every driver reaches the kernel only
// through a Sys, so tests replace it with a fake that plays the device (the
// V4L2 ioctl protocol, an I2C bus, a CAN socket) and checks what was asked.
//
// Results follow the kernel's convention instead of errno: a value >= 0 is
// success, a negative value is -errno. That keeps errno (a thread-local that
// any library call may clobber) out of the drivers' control flow.
#pragma once

#include <poll.h>
#include <sys/socket.h>
#include <sys/types.h>

#include <cstddef>
#include <cstdint>

namespace ratslam::drivers {

class Sys {
public:
    virtual ~Sys() = default;

    virtual int open(const char* path, int flags) = 0;
    virtual int close(int fd) = 0;
    virtual int ioctl(int fd, unsigned long request, void* arg) = 0;
    // On success stores the mapping in *addr and returns 0.
    virtual int mmap(std::size_t length, int prot, int flags, int fd, off_t offset,
                     void** addr) = 0;
    virtual int munmap(void* addr, std::size_t length) = 0;
    virtual int poll(pollfd* fds, nfds_t count, int timeout_ms) = 0;
    virtual ssize_t read(int fd, void* buf, std::size_t count) = 0;
    virtual ssize_t write(int fd, const void* buf, std::size_t count) = 0;
    virtual int socket(int domain, int type, int protocol) = 0;
    virtual int bind(int fd, const sockaddr* addr, socklen_t length) = 0;
    virtual int setsockopt(int fd, int level, int name, const void* value,
                           socklen_t length) = 0;
    // A CLOCK_MONOTONIC timerfd (non-blocking) and its one-shot arming; used
    // for reconnection back-off so that a waiting driver still has an fd to poll.
    virtual int timerfd_create() = 0;
    virtual int timerfd_arm(int fd, std::int64_t delay_ns) = 0;
};

// The real system calls (retried on EINTR where that is safe).
Sys& real_sys();

// strerror text of a -errno result, e.g. errno_text(-ENODEV).
const char* errno_text(int negative_errno);

}  // namespace ratslam::drivers
