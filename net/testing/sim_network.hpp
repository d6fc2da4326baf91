// A simulated network of net::Node, for the tests and the bandwidth
// measurement: seeded loss, duplication, reordering (random delays) and
// partitions, in simulated time. Deterministic for a given seed.
#pragma once

#include <cstdint>
#include <functional>
#include <memory>
#include <queue>
#include <random>
#include <vector>

#include "ratslam/net/node.hpp"

namespace ratslam::net::sim {

struct LinkModel {
    double loss = 0.0;         // per datagram and receiver
    double duplicate = 0.0;    // chance of a second copy
    std::int64_t min_delay_ms = 1, max_delay_ms = 1;  // uniform: reorders when max > min
};

class Network {
public:
    Network(std::uint32_t seed, LinkModel link) : rng_(seed), link_(link) {}

    // Nodes are addressed by index (Endpoint.addr).
    std::size_t add(std::unique_ptr<Node> node) {
        nodes_.push_back(std::move(node));
        sent_bytes_.push_back(0);
        return nodes_.size() - 1;
    }
    Node& node(std::size_t i) { return *nodes_[i]; }
    std::size_t size() const { return nodes_.size(); }
    void replace(std::size_t i, std::unique_ptr<Node> node) { nodes_[i] = std::move(node); }
    // blocked(now, from, to): true while the two cannot hear each other.
    void set_partition(std::function<bool(std::int64_t, std::size_t, std::size_t)> blocked) {
        blocked_ = std::move(blocked);
    }
    std::uint64_t sent_bytes(std::size_t i) const { return sent_bytes_[i]; }

    // Delivers what is due, then polls every node, at time `now`.
    void step(std::int64_t now) {
        while (!queue_.empty() && queue_.top().at <= now) {
            Packet p = queue_.top();
            queue_.pop();
            nodes_[p.to]->receive(p.bytes, Endpoint{static_cast<std::uint32_t>(p.from), 1}, now);
        }
        for (std::size_t i = 0; i < nodes_.size(); ++i) {
            nodes_[i]->poll(now, [&](const Endpoint* to, std::span<const std::uint8_t> b) {
                sent_bytes_[i] += b.size();
                if (to == nullptr) {
                    for (std::size_t j = 0; j < nodes_.size(); ++j)
                        if (j != i) transmit(now, i, j, b);
                } else if (to->addr < nodes_.size()) {
                    transmit(now, i, to->addr, b);
                }
            });
        }
    }

    void transmit(std::int64_t now, std::size_t from, std::size_t to, std::span<const std::uint8_t> b) {
        if (blocked_ && blocked_(now, from, to)) return;
        const int copies = 1 + (chance(link_.duplicate) ? 1 : 0);
        for (int c = 0; c < copies; ++c) {
            if (chance(link_.loss)) continue;
            std::uniform_int_distribution<std::int64_t> delay(link_.min_delay_ms, link_.max_delay_ms);
            queue_.push(Packet{now + delay(rng_), seq_++, from, to, std::vector<std::uint8_t>(b.begin(), b.end())});
        }
    }

private:
    struct Packet {
        std::int64_t at;
        std::uint64_t order;
        std::size_t from, to;
        std::vector<std::uint8_t> bytes;
        bool operator>(const Packet& o) const { return at != o.at ? at > o.at : order > o.order; }
    };
    bool chance(double p) { return p > 0.0 && std::uniform_real_distribution<double>(0.0, 1.0)(rng_) < p; }

    std::mt19937 rng_;
    LinkModel link_;
    std::vector<std::unique_ptr<Node>> nodes_;
    std::vector<std::uint64_t> sent_bytes_;
    std::priority_queue<Packet, std::vector<Packet>, std::greater<Packet>> queue_;
    std::uint64_t seq_ = 0;
    std::function<bool(std::int64_t, std::size_t, std::size_t)> blocked_;
};

}  // namespace ratslam::net::sim
