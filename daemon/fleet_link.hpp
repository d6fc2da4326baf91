// The daemon's seam to its peers: the robot's FleetMember (core/fleet.hpp) on
// one side, net::Node and its UDP transport (net/) on the other. What the
// robot publishes is offered to the node; what the node receives goes into
// the robot, in the node's delivery order. The event loop calls it:
//     socket readable -> on_readable(now)
//     fleet timer     -> on_timer(now)    (sends what is due)
//     after a frame   -> after_frame(now) (evidence, publishing)
#pragma once

#include <cstdint>
#include <memory>
#include <string>
#include <vector>

#include "daemon_config.hpp"
#include "ratslam/fleet.hpp"
#include "ratslam/net/node.hpp"
#include "ratslam/net/udp_socket.hpp"

namespace ratslam::daemon {

class FleetLink {
public:
    // Loads the key (file or credential), sizes the node's store for the
    // engine's capacities and opens the socket. On failure `key` is the
    // [fleet] key at fault.
    bool open(const FleetConfig& config, const Params& params, std::uint16_t robot, FleetMember& member,
              std::string& key, std::string& error);

    int fd() const { return transport_.fd(); }
    void on_readable(std::int64_t now_ms);
    void on_timer(std::int64_t now_ms);
    // The robot processed a frame (member.observe done by the caller).
    void after_frame(std::int64_t now_ms);

    std::size_t peers() const { return node_ ? node_->peers() : 0; }
    std::uint64_t dropped() const { return node_ ? node_->counters().total_drops() : 0; }
    std::uint64_t offered() const { return offered_; }
    std::uint64_t refused() const { return refused_; }
    const net::Node* node() const { return node_.get(); }
    // A robot of the fleet whose datagrams were dropped for another template
    // or pose-cell geometry, once per robot (the first
    // net::Counters::kOtherStructureSenders of them): true with its id, for
    // the log.
    bool take_other_geometry(std::uint16_t& robot);

private:
    void offer_published();

    FleetMember* member_ = nullptr;
    std::unique_ptr<net::Node> node_;
    net::UdpTransport transport_;
    std::vector<Delta> published_;  // reserved at open
    std::uint64_t offered_ = 0, refused_ = 0;
    std::size_t named_ = 0;  // of the node's other-structure senders, those taken
};

// The log line for the loop closures between the maps found since `logged`
// (MapMeetings' counters as of the last line): "met peers' places again off
// the map at frame F: ...". Returns snprintf's count, or 0 (and writes
// nothing) when no closure is new: the joins where the map agreed are
// routine, counted in the status line only.
int meeting_closure_line(char* out, std::size_t size, std::uint64_t frame, const MeetingCounters& now,
                         const MeetingCounters& logged);

}  // namespace ratslam::daemon
