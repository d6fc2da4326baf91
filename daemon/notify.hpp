// systemd's notification protocol (sd_notify(3)), without libsystemd: one
// datagram per message to the AF_UNIX socket named by $NOTIFY_SOCKET ('@' =
// the abstract namespace). Without $NOTIFY_SOCKET every send is a no-op, so
// the daemon runs the same outside systemd.
#pragma once

#include <sys/socket.h>
#include <sys/un.h>

#include <cstdint>
#include <string>

namespace ratslam::daemon {

class Notifier {
public:
    Notifier() = default;
    ~Notifier();
    Notifier(const Notifier&) = delete;
    Notifier& operator=(const Notifier&) = delete;

    // Reads $NOTIFY_SOCKET and $WATCHDOG_USEC/$WATCHDOG_PID. False with `error`
    // set only if the variable is there but unusable.
    bool open_from_environment(std::string& error);
    bool enabled() const { return fd_ >= 0; }
    // The interval systemd expects pings at, 0 = no watchdog.
    std::uint64_t watchdog_usec() const { return watchdog_usec_; }
    // Sends `message` ("READY=1", "STATUS=..."); no allocation.
    void send(const char* message) const;

private:
    int fd_ = -1;
    sockaddr_un address_{};
    socklen_t address_size_ = 0;
    std::uint64_t watchdog_usec_ = 0;
};

// Whether the watchdog may be fed: only when frames were processed since the
// previous ping, so a stalled source or engine lets systemd restart us.
inline bool watchdog_due(std::uint64_t frames_now, std::uint64_t frames_at_last_ping) {
    return frames_now > frames_at_last_ping;
}

}  // namespace ratslam::daemon
