// The socket-free protocol engine of peer-to-peer sharing: bytes in, bytes
// out, explicit time. No sockets, clocks or randomness inside: the session id
// and `now` come from the caller, so a simulated network drives it
// deterministically (tests/net) and a thin socket layer drives it in the
// daemon (udp_socket.hpp).
//
// What it does:
//  - holds a bounded store of deltas, its own (offer) and other robots'
//    (received), by origin and kind, in preallocated arrays indexed by seq;
//  - every announce interval, sends everyone a Summary: per origin and kind,
//    the count of contiguous seqs it holds from 0 (its high-water mark);
//  - sends its own new deltas to everyone as they are offered;
//  - on a peer's Summary, pulls from that peer what it lacks (seq ranges from
//    its own high-water mark), so a robot that missed messages, restarted or
//    was out of range catches up with only what it lacks, relayed by anyone
//    who holds it (partitions heal transitively);
//  - answers peers' Pulls with the deltas it holds;
//  - caps its send rate with a token bucket.
// Applying a delta it already holds changes nothing, and deltas may arrive in
// any order: the store is a grow-only set keyed by (origin, kind, seq).
//
// Delivery to the application (take_received): each received delta exactly
// once, in seq order per (origin, kind): seq n is delivered only after 0..n-1.
// Within one call an origin's templates come before its experiences, then
// links, then merges, but cross-kind (and cross-origin) references are NOT
// gated: an experience may be delivered before the template it names if that
// template has not arrived yet. The application resolves such references
// (the fleet merge logic holds unresolved items until their targets come).
#pragma once

#include <array>
#include <cstddef>
#include <cstdint>
#include <span>
#include <vector>

#include "ratslam/delta.hpp"
#include "ratslam/net/crypto.hpp"
#include "ratslam/net/reassembly.hpp"
#include "ratslam/net/wire.hpp"

namespace ratslam::net {

// An IPv4 endpoint, host byte order (the simulator uses addr = node index).
struct Endpoint {
    std::uint32_t addr = 0;
    std::uint16_t port = 0;
    friend bool operator==(const Endpoint&, const Endpoint&) = default;
};

struct NodeConfig {
    std::uint16_t robot = 0;
    std::uint64_t session = 0;  // random at each start (random_session_id()); nonce prefix
    std::uint32_t template_cells = 600;
    std::uint16_t structure = 0;  // structure_tag of our parameters: peers must send the same
    std::uint32_t max_template_cells = 1u << 16;
    std::size_t max_origins = 8;  // this robot included; at most kMaxSummaryOrigins
    std::uint32_t capacity[kKinds] = {2048, 2048, 4096, 256};  // per origin: templates, experiences, links, merges
    std::size_t max_peers = 8;
    ReassemblyConfig reassembly;
    std::int64_t announce_interval_ms = 500;
    std::int64_t pull_interval_ms = 150;  // per (origin, kind): no second pull sooner
    std::uint32_t pull_windows = 2;       // 64-seq windows pulled per (origin, kind) and interval
    std::int64_t peer_timeout_ms = 10000; // a silent peer's slot may be reused after this
    double rate_bytes_per_s = 100000.0;   // token bucket: long-run send rate
    double burst_bytes = 16384.0;         // and its depth
    int zstd_level = 3;
};

struct Counters {
    std::uint64_t dropped[static_cast<int>(Error::Count)] = {};
    std::uint64_t datagrams_in = 0, datagrams_out = 0, bytes_in = 0, bytes_out = 0;
    std::uint64_t own_ignored = 0;   // our own datagrams looped back
    // The robots dropped for OtherStructure, each once, in the order first
    // dropped (the first kOtherStructureSenders of them: fixed memory).
    static constexpr std::size_t kOtherStructureSenders = 8;
    std::array<std::uint16_t, kOtherStructureSenders> other_structure_senders{};
    std::size_t other_structure_count = 0;
    std::uint64_t applied = 0;       // new deltas stored
    std::uint64_t duplicates = 0;    // deltas already held
    std::uint64_t pulls_sent = 0, pulls_received = 0, pulls_served = 0, summaries_sent = 0;
    std::uint64_t rate_limited = 0;  // polls that stopped for lack of tokens
    std::uint64_t drops(Error e) const { return dropped[static_cast<int>(e)]; }
    std::uint64_t total_drops() const {
        std::uint64_t n = 0;
        for (std::uint64_t d : dropped) n += d;
        return n;
    }
};

class Node {
public:
    Node(const NodeConfig& config, const Key& key);
    Node(const Node&) = delete;
    Node& operator=(const Node&) = delete;

    bool ok() const { return codec_.ok(); }
    std::uint16_t robot() const { return config_.robot; }

    // A local delta: its id's robot must be ours and its seq the next of its
    // kind (offering the same one again is a no-op). Templates must have
    // template_cells pixels (copied into the store).
    Error offer(const Delta& d);

    // One datagram from `from`. Never throws, never allocates; a refused
    // datagram is counted under its reason.
    void receive(std::span<const std::uint8_t> datagram, const Endpoint& from, std::int64_t now_ms);

    // Produces what is due at now_ms: send(const Endpoint* to, span bytes),
    // to == nullptr meaning every peer (the multicast group and static list).
    template <class F>
    void poll(std::int64_t now_ms, F&& send) {
        auto* f = &send;
        poll_impl(now_ms, f, [](void* ctx, const Endpoint* to, std::span<const std::uint8_t> b) {
            (*static_cast<decltype(f)>(ctx))(to, b);
        });
    }

    // Calls deliver(const Delta&) for each received delta not yet delivered
    // (see the header comment for the order). Pointers in the delta are valid
    // during the call only.
    template <class F>
    void take_received(F&& deliver) {
        auto* f = &deliver;
        take_impl(f, [](void* ctx, const Delta& d) { (*static_cast<decltype(f)>(ctx))(d); });
    }

    // Count of contiguous seqs of (origin, kind) held from 0.
    std::uint32_t high_water(std::uint16_t origin, DeltaKind kind) const;
    void summary(Summary& out) const;
    // FNV-1a 64 over every held delta in canonical form, by origin, kind, seq:
    // equal digests = identical shared structures.
    std::uint64_t digest() const;
    std::size_t held_total() const;
    const Counters& counters() const { return counters_; }
    std::size_t memory_bytes() const;
    std::size_t peers() const;

private:
    using SendFn = void (*)(void*, const Endpoint*, std::span<const std::uint8_t>);
    using DeliverFn = void (*)(void*, const Delta&);

    struct KindStore {
        std::vector<std::uint8_t> held;
        std::uint32_t high_water = 0;
        std::uint32_t delivered = 0;
        std::uint32_t count = 0;
        std::int64_t last_pull = -1;
    };
    struct Origin {
        bool used = false;
        std::uint16_t id = 0;
        std::vector<TemplateDelta> templates;
        std::vector<std::uint8_t> pixels;
        std::vector<ExperienceDelta> experiences;
        std::vector<LinkDelta> links;
        std::vector<MergeDelta> merges;
        KindStore kinds[kKinds];
    };
    struct Task {  // deltas to send to a peer: (origin, kind, first + bit)
        std::uint16_t origin = 0;
        DeltaKind kind = DeltaKind::Template;
        std::uint32_t first = 0;
        std::uint64_t want = 0;
    };
    static constexpr int kTasks = 16;
    struct Peer {
        bool used = false;
        std::uint16_t robot = 0;
        Endpoint endpoint;
        std::uint64_t session = 0, prev_session = 0;
        ReplayWindow window, prev_window;
        bool has_prev = false;
        std::int64_t last_seen = 0;
        Task serve[kTasks];  // pulls it asked us for
        int n_serve = 0;
        Pull pulls[kTasks];  // pulls we owe it
        int n_pulls = 0;
    };

    void poll_impl(std::int64_t now, void* ctx, SendFn send);
    void take_impl(void* ctx, DeliverFn deliver);
    Origin* find_origin(std::uint16_t id);
    const Origin* find_origin(std::uint16_t id) const;
    Origin* origin_for(std::uint16_t id);
    Peer* peer_for(std::uint16_t robot, std::int64_t now);
    void drop(Error e) { ++counters_.dropped[static_cast<int>(e)]; }
    void note_other_structure(std::uint16_t sender);
    void handle(MsgType type, std::span<const std::uint8_t> body, Peer& peer, std::int64_t now);
    void on_summary(const Summary& s, Peer& peer, std::int64_t now);
    void pull_holes(Origin& o, int k, std::uint32_t end, Peer& peer, std::int64_t now);
    Error store(Origin& o, const Delta& d);
    bool held(const Origin& o, DeltaKind k, std::uint32_t seq) const;
    Delta get(const Origin& o, DeltaKind k, std::uint32_t seq) const;
    // Encodes, fragments, seals and sends one message; false if it could not.
    bool send_message(MsgType type, std::uint64_t msg_id, std::span<const std::uint8_t> body, const Endpoint* to,
                      void* ctx, SendFn send);
    bool send_delta(const Delta& d, const Endpoint* to, void* ctx, SendFn send);

    NodeConfig config_;
    Key key_;
    TemplateCodec codec_;
    Reassembler reassembler_;
    std::vector<Origin> origins_;  // [0] is this robot
    std::vector<Peer> peers_;
    std::uint64_t counter_ = 0;
    std::uint64_t msg_id_ = kOtherMessageIds;
    std::uint32_t broadcast_next_[kKinds] = {};
    std::int64_t next_announce_ = 0, announce_phase_ = 0;
    double tokens_ = 0.0;
    std::int64_t last_refill_ = 0;
    bool started_ = false;
    std::size_t serve_cursor_ = 0;
    Counters counters_;
    // Preallocated per-datagram buffers.
    std::vector<std::uint8_t> rx_plain_, rx_pixels_, tx_body_, tx_datagram_;
    mutable std::vector<std::uint8_t> scratch_;
    Summary rx_summary_, tx_summary_;
};

}  // namespace ratslam::net
