#include "notify.hpp"

#include <unistd.h>

#include <cerrno>
#include <cstddef>
#include <cstdlib>
#include <cstring>

namespace ratslam::daemon {

Notifier::~Notifier() {
    if (fd_ >= 0) ::close(fd_);
}

namespace {

// $WATCHDOG_USEC applies to us only if $WATCHDOG_PID is unset or our pid.
std::uint64_t watchdog_from_environment() {
    const char* usec = std::getenv("WATCHDOG_USEC");
    if (usec == nullptr) return 0;
    if (const char* pid = std::getenv("WATCHDOG_PID"))
        if (std::strtoll(pid, nullptr, 10) != static_cast<long long>(::getpid())) return 0;
    char* end = nullptr;
    const unsigned long long v = std::strtoull(usec, &end, 10);
    return end != usec && *end == '\0' ? v : 0;
}

}  // namespace

bool Notifier::open_from_environment(std::string& error) {
    watchdog_usec_ = watchdog_from_environment();
    const char* path = std::getenv("NOTIFY_SOCKET");
    if (path == nullptr || path[0] == '\0') return true;
    const std::size_t length = std::strlen(path);
    if ((path[0] != '/' && path[0] != '@') || length >= sizeof address_.sun_path) {
        error = std::string("NOTIFY_SOCKET '") + path + "': not an absolute path or @abstract name that fits";
        return false;
    }
    address_.sun_family = AF_UNIX;
    std::memcpy(address_.sun_path, path, length);
    if (path[0] == '@') address_.sun_path[0] = '\0';  // the abstract namespace
    address_size_ = static_cast<socklen_t>(offsetof(sockaddr_un, sun_path) + length);
    fd_ = ::socket(AF_UNIX, SOCK_DGRAM | SOCK_CLOEXEC | SOCK_NONBLOCK, 0);
    if (fd_ < 0) {
        error = std::string("NOTIFY_SOCKET: socket: ") + std::strerror(errno);
        return false;
    }
    return true;
}

void Notifier::send(const char* message) const {
    if (fd_ < 0) return;
    // A lost notification is not fatal: systemd's timeouts cover it.
    (void)::sendto(fd_, message, std::strlen(message), MSG_NOSIGNAL,
                   reinterpret_cast<const sockaddr*>(&address_), address_size_);
}

}  // namespace ratslam::daemon
