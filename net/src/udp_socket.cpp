#include "ratslam/net/udp_socket.hpp"

#include <arpa/inet.h>
#include <fcntl.h>
#include <net/if.h>
#include <netinet/in.h>
#include <poll.h>
#include <sys/socket.h>
#include <unistd.h>

#include <cerrno>
#include <cstdlib>
#include <cstring>

namespace ratslam::net {

namespace {

bool parse_ipv4(const std::string& text, std::uint32_t& out) {
    in_addr a{};
    if (inet_pton(AF_INET, text.c_str(), &a) != 1) return false;
    out = ntohl(a.s_addr);
    return true;
}

sockaddr_in to_sockaddr(const Endpoint& e) {
    sockaddr_in sa{};
    sa.sin_family = AF_INET;
    sa.sin_addr.s_addr = htonl(e.addr);
    sa.sin_port = htons(e.port);
    return sa;
}

std::string errno_text(const char* what) { return std::string(what) + ": " + std::strerror(errno); }

}  // namespace

bool parse_endpoint(const std::string& text, Endpoint& out) {
    const std::size_t colon = text.rfind(':');
    if (colon == std::string::npos || colon + 1 >= text.size()) return false;
    std::uint32_t addr = 0;
    if (!parse_ipv4(text.substr(0, colon), addr)) return false;
    char* end = nullptr;
    const long port = std::strtol(text.c_str() + colon + 1, &end, 10);
    if (*end != '\0' || port <= 0 || port > 65535) return false;
    out = Endpoint{addr, static_cast<std::uint16_t>(port)};
    return true;
}

UdpTransport::~UdpTransport() { close(); }

void UdpTransport::close() {
    if (fd_ >= 0) ::close(fd_);
    fd_ = -1;
}

bool UdpTransport::open(const UdpConfig& config, std::string& error) {
    close();
    config_ = config;
    std::uint32_t bind_addr = 0, iface = 0;
    unsigned iface_index = 0;  // by name; 0: by address (iface)
    if (!parse_ipv4(config.bind_address, bind_addr)) {
        error = "bad bind address " + config.bind_address;
        return false;
    }
    if (config.multicast) {
        if (!parse_ipv4(config.multicast_group, group_.addr) || (group_.addr >> 28) != 0xE) {
            error = "bad multicast group " + config.multicast_group;
            return false;
        }
        group_.port = config.port;
        // An interface's address, or its name (wlan0): robots often have
        // several links and the fleet lives on one of them.
        if (!parse_ipv4(config.multicast_interface, iface)) {
            iface_index = if_nametoindex(config.multicast_interface.c_str());
            if (iface_index == 0) {
                error = "multicast interface '" + config.multicast_interface +
                        "' is neither an a.b.c.d address nor a network interface here";
                return false;
            }
        }
    }
    fd_ = ::socket(AF_INET, SOCK_DGRAM | SOCK_NONBLOCK | SOCK_CLOEXEC, 0);
    if (fd_ < 0) {
        error = errno_text("socket");
        return false;
    }
    const int one = 1;
    ::setsockopt(fd_, SOL_SOCKET, SO_REUSEADDR, &one, sizeof one);
    const sockaddr_in sa = to_sockaddr(Endpoint{bind_addr, config.port});
    if (::bind(fd_, reinterpret_cast<const sockaddr*>(&sa), sizeof sa) != 0) {
        error = errno_text("bind");
        close();
        return false;
    }
    sockaddr_in bound{};
    socklen_t len = sizeof bound;
    if (::getsockname(fd_, reinterpret_cast<sockaddr*>(&bound), &len) == 0)
        local_ = Endpoint{ntohl(bound.sin_addr.s_addr), ntohs(bound.sin_port)};
    if (config.multicast) {
        const unsigned char ttl = 1;    // the local link only
        const unsigned char loop = 0;   // not our own datagrams
        // ip_mreqn names the interface by index or by address (ip(7)); Linux
        // takes it for both the membership and the outgoing interface.
        ip_mreqn mreq{};
        mreq.imr_multiaddr.s_addr = htonl(group_.addr);
        mreq.imr_address.s_addr = htonl(iface);
        mreq.imr_ifindex = static_cast<int>(iface_index);
        if (::setsockopt(fd_, IPPROTO_IP, IP_MULTICAST_TTL, &ttl, sizeof ttl) != 0 ||
            ::setsockopt(fd_, IPPROTO_IP, IP_MULTICAST_LOOP, &loop, sizeof loop) != 0 ||
            ::setsockopt(fd_, IPPROTO_IP, IP_MULTICAST_IF, &mreq, sizeof mreq) != 0 ||
            ::setsockopt(fd_, IPPROTO_IP, IP_ADD_MEMBERSHIP, &mreq, sizeof mreq) != 0) {
            error = errno_text("multicast set-up");
            close();
            return false;
        }
    }
    return true;
}

int UdpTransport::pump(Node& node, std::int64_t now_ms, int max_datagrams) {
    int n = 0;
    while (fd_ >= 0 && n < max_datagrams) {
        sockaddr_in from{};
        socklen_t len = sizeof from;
        // MSG_TRUNC: the real length, so oversized datagrams are seen (and dropped) as such.
        const ssize_t got = ::recvfrom(fd_, rx_, sizeof rx_, MSG_TRUNC, reinterpret_cast<sockaddr*>(&from), &len);
        if (got < 0) break;  // EAGAIN: nothing more waiting (or an error: try again next time)
        ++n;
        const std::size_t size = static_cast<std::size_t>(got) > sizeof rx_ ? sizeof rx_ : static_cast<std::size_t>(got);
        node.receive(std::span<const std::uint8_t>(rx_, size), Endpoint{ntohl(from.sin_addr.s_addr), ntohs(from.sin_port)},
                     now_ms);
    }
    return n;
}

void UdpTransport::send_to(const Endpoint& to, std::span<const std::uint8_t> bytes) {
    const sockaddr_in sa = to_sockaddr(to);
    if (::sendto(fd_, bytes.data(), bytes.size(), 0, reinterpret_cast<const sockaddr*>(&sa), sizeof sa) < 0)
        ++send_errors_;
}

void UdpTransport::flush(Node& node, std::int64_t now_ms) {
    if (fd_ < 0) return;
    node.poll(now_ms, [this](const Endpoint* to, std::span<const std::uint8_t> bytes) {
        if (to != nullptr) {
            send_to(*to, bytes);
            return;
        }
        if (config_.multicast) send_to(group_, bytes);
        for (const Endpoint& p : config_.static_peers) send_to(p, bytes);
    });
}

bool UdpTransport::wait_readable(int timeout_ms) const {
    if (fd_ < 0) return false;
    pollfd p{fd_, POLLIN, 0};
    return ::poll(&p, 1, timeout_ms) > 0 && (p.revents & POLLIN) != 0;
}

}  // namespace ratslam::net
