// The thin socket layer under net::Node: one non-blocking IPv4 UDP socket,
// multicast discovery on the local link (TTL 1, our own datagrams not looped
// back) and/or a static peer list for networks without multicast. The
// daemon's event loop drives it:
//     fd readable -> transport.pump(node, now)   (recvfrom -> node.receive)
//     timer       -> transport.flush(node, now)  (node.poll -> sendto)
// pump() reads a bounded number of datagrams per call, so a flood cannot
// starve the frame loop; the kernel drops what the socket buffer cannot hold.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include "ratslam/net/node.hpp"

namespace ratslam::net {

struct UdpConfig {
    std::string bind_address = "0.0.0.0";
    std::uint16_t port = 47474;
    bool multicast = true;
    std::string multicast_group = "239.255.74.74";  // organisation-local scope
    std::string multicast_interface = "0.0.0.0";    // interface address (any if 0.0.0.0) or name (wlan0)
    std::vector<Endpoint> static_peers;              // every "broadcast" also goes to each
};

// "a.b.c.d:port" -> Endpoint (host order); false if malformed.
bool parse_endpoint(const std::string& text, Endpoint& out);

class UdpTransport {
public:
    UdpTransport() = default;
    ~UdpTransport();
    UdpTransport(const UdpTransport&) = delete;
    UdpTransport& operator=(const UdpTransport&) = delete;

    bool open(const UdpConfig& config, std::string& error);
    void close();
    int fd() const { return fd_; }
    Endpoint local() const { return local_; }

    // Reads up to max_datagrams waiting datagrams into node.receive; returns
    // how many were read.
    int pump(Node& node, std::int64_t now_ms, int max_datagrams = 64);
    // node.poll: sends what is due.
    void flush(Node& node, std::int64_t now_ms);
    // Waits up to timeout_ms for the socket to be readable (poll(2)).
    bool wait_readable(int timeout_ms) const;

    std::uint64_t send_errors() const { return send_errors_; }

private:
    void send_to(const Endpoint& to, std::span<const std::uint8_t> bytes);

    int fd_ = -1;
    UdpConfig config_;
    Endpoint group_;
    Endpoint local_;
    std::uint8_t rx_[kMaxDatagram + 1] = {};
    std::uint64_t send_errors_ = 0;
};

}  // namespace ratslam::net
