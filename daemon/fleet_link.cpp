#include "fleet_link.hpp"

#include <algorithm>
#include <cinttypes>
#include <cstdio>

#include "ratslam/net/crypto.hpp"

namespace ratslam::daemon {

bool FleetLink::open(const FleetConfig& config, const Params& params, std::uint16_t robot, FleetMember& member,
                     std::string& key, std::string& error) {
    member_ = &member;
    key = "key_file";
    if (!net::crypto_init()) {
        error = "libsodium cannot be initialised";
        return false;
    }
    net::Key fleet_key;
    const bool loaded = config.key_file.empty() ? net::load_key_credential(config.key_credential, fleet_key, error)
                                                : net::load_key_file(config.key_file, fleet_key, error);
    if (!loaded) {
        if (config.key_file.empty()) key = "key_credential";
        return false;
    }
    net::NodeConfig n;
    n.robot = robot;
    // A fresh random session at every start: with the packet counter it makes
    // the nonces, which then never repeat across restarts.
    n.session = net::random_session_id();
    n.template_cells = static_cast<std::uint32_t>(params.lv.template_x_size * params.lv.template_y_size);
    n.structure = structure_tag(params);
    n.max_template_cells = std::max(n.template_cells, n.max_template_cells);
    n.max_peers = static_cast<std::size_t>(config.max_peers);
    n.max_origins = std::min<std::size_t>(static_cast<std::size_t>(config.max_peers) + 1, net::kMaxSummaryOrigins);
    // Per origin as much as one robot can make: the engine's own capacities.
    n.capacity[0] = params.lv.vt_max_templates;
    n.capacity[1] = params.em.exp_max_experiences;
    n.capacity[2] = params.em.exp_max_links;
    n.rate_bytes_per_s = config.rate_bytes_per_s;
    node_ = std::make_unique<net::Node>(n, fleet_key);
    if (!node_->ok()) {
        key = "enabled";
        error = "the template compressor cannot be set up";
        return false;
    }
    net::UdpConfig u;
    u.port = config.port;
    u.multicast = config.multicast;
    u.multicast_group = config.multicast_group;
    u.multicast_interface = config.multicast_interface;
    for (const std::string& p : config.peers) {
        net::Endpoint e;
        if (!net::parse_endpoint(p, e)) {
            key = "peers";
            error = "'" + p + "' is not an a.b.c.d:port address";
            return false;
        }
        u.static_peers.push_back(e);
    }
    if (!transport_.open(u, error)) {
        key = error.starts_with("multicast interface") ? "multicast_interface"
              : error.starts_with("bad multicast group") ? "multicast_group"
                                                         : "port";
        return false;
    }
    // What one frame can publish: a template, an experience, a few links, and
    // after a merge the joins and the merge event.
    published_.reserve(256);
    return true;
}

void FleetLink::offer_published() {
    published_.clear();
    member_->publish(published_);
    for (const Delta& d : published_) {
        if (node_->offer(d) == net::Error::Ok)
            ++offered_;
        else
            ++refused_;
    }
}

void FleetLink::on_readable(std::int64_t now_ms) {
    transport_.pump(*node_, now_ms);
    node_->take_received([this](const Delta& d) { member_->receive(d); });
    // A peer's merge event may have merged us: our joins go out too.
    offer_published();
}

bool FleetLink::take_other_geometry(std::uint16_t& robot) {
    if (!node_) return false;
    const net::Counters& c = node_->counters();
    if (named_ == c.other_structure_count) return false;
    robot = c.other_structure_senders[named_++];
    return true;
}

void FleetLink::on_timer(std::int64_t now_ms) { transport_.flush(*node_, now_ms); }

void FleetLink::after_frame(std::int64_t now_ms) {
    offer_published();
    transport_.flush(*node_, now_ms);
}

int meeting_closure_line(char* out, std::size_t size, std::uint64_t frame, const MeetingCounters& now,
                         const MeetingCounters& logged) {
    if (now.closures == logged.closures) return 0;
    return std::snprintf(out, size,
                         "met peers' places again off the map at frame %" PRIu64
                         ": a loop closed between the maps, %u joins (since the merges %u joins, %u of them in %u "
                         "closures; %u refused for a full link arena)",
                         frame, now.closing_joins - logged.closing_joins, now.joins, now.closing_joins, now.closures,
                         now.refused);
}

}  // namespace ratslam::daemon
