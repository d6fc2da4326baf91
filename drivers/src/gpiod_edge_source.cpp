#include "ratslam_drivers/gpiod_edge_source.hpp"

#include <fcntl.h>
#include <gpiod.h>
#include <sys/epoll.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <cstring>

#include "error_text.hpp"

namespace ratslam::drivers {

GpiodEdgeSource::~GpiodEdgeSource() { close(); }

void GpiodEdgeSource::close() {
    for (auto& line : lines_) {
        if (line) gpiod_line_release(line);
        line = nullptr;
    }
    fds_.fill(-1);
    if (chip_) gpiod_chip_close(chip_);
    chip_ = nullptr;
    if (epoll_fd_ >= 0) ::close(epoll_fd_);
    epoll_fd_ = -1;
}

bool GpiodEdgeSource::open(const GpioEncoderConfig& config, std::string& error) {
    close();
    error_.reserve(256);
    chip_ = gpiod_chip_open_lookup(config.chip.c_str());
    if (!chip_) {
        error = config.chip + ": cannot open the GPIO chip: " + std::strerror(errno);
        return false;
    }
    epoll_fd_ = epoll_create1(EPOLL_CLOEXEC);
    if (epoll_fd_ < 0) {
        error = std::string("epoll_create1: ") + std::strerror(errno);
        close();
        return false;
    }
    for (int i = 0; i < kEncoderLines; ++i) {
        const std::string where = config.chip + " line " + std::to_string(config.offsets[i]);
        gpiod_line* line = gpiod_chip_get_line(chip_, config.offsets[i]);
        if (!line) {
            error = where + ": no such line: " + std::strerror(errno);
            close();
            return false;
        }
        if (gpiod_line_request_both_edges_events(line, config.consumer.c_str()) != 0) {
            error = where + ": request: " + std::strerror(errno);
            close();
            return false;
        }
        lines_[i] = line;
        const int level = gpiod_line_get_value(line);
        const int fd = gpiod_line_event_get_fd(line);
        epoll_event ev{};
        ev.events = EPOLLIN;
        ev.data.u32 = static_cast<std::uint32_t>(i);
        if (level < 0 || fd < 0 || ::fcntl(fd, F_SETFL, ::fcntl(fd, F_GETFL) | O_NONBLOCK) != 0 ||
            epoll_ctl(epoll_fd_, EPOLL_CTL_ADD, fd, &ev) != 0) {
            error = where + ": set-up of its events: " + std::strerror(errno);
            close();
            return false;
        }
        levels_[i] = level == 1;
        fds_[i] = fd;
    }
    return true;
}

int GpiodEdgeSource::read_events(EdgeEvent* out, int max) {
    if (epoll_fd_ < 0) return -EBADF;
    int n = 0;
    for (int i = 0; i < kEncoderLines && n < max; ++i) {
        // Small stack batches; the descriptors are non-blocking, so an empty queue is EAGAIN.
        gpiod_line_event events[16];
        const unsigned want = static_cast<unsigned>(std::min(max - n, 16));
        const int got = gpiod_line_event_read_fd_multiple(fds_[i], events, want);
        if (got < 0) {
            if (errno == EAGAIN) continue;
            const int e = errno;
            detail::format_into(error_, "GPIO line %d: reading events: %s", i, std::strerror(e));
            return -e;
        }
        for (int k = 0; k < got; ++k) {
            out[n].t_ns = static_cast<std::int64_t>(events[k].ts.tv_sec) * 1000000000 + events[k].ts.tv_nsec;
            out[n].line = static_cast<std::uint8_t>(i);
            out[n].rising = events[k].event_type == GPIOD_LINE_EVENT_RISING_EDGE;
            ++n;
        }
    }
    // Per-line queues: restore the time order across lines (std::sort does not allocate).
    std::sort(out, out + n, [](const EdgeEvent& a, const EdgeEvent& b) { return a.t_ns < b.t_ns; });
    return n;
}

}  // namespace ratslam::drivers
