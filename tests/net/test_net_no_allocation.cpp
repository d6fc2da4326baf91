// Counts heap allocations (operator new) on the per-datagram path: once two
// Nodes are built and warmed up, offering, receiving, polling and delivering
// must not allocate.
#include <gtest/gtest.h>

#include <array>

#include "counting_allocator.hpp"
#include "net_test_util.hpp"
#include "ratslam/net/node.hpp"

using namespace ratslam;
using namespace ratslam::net;

namespace {

struct Wire {  // a preallocated in-flight buffer between two nodes
    std::array<std::array<std::uint8_t, kMaxDatagram>, 512> data{};
    std::array<std::size_t, 512> size{};
    std::size_t n = 0;
    std::uint32_t rng = 1;
    void push(std::span<const std::uint8_t> b) {
        rng = rng * 1664525u + 1013904223u;
        if ((rng >> 24) < 64 || n == data.size()) return;  // a quarter lost
        std::copy(b.begin(), b.end(), data[n].begin());
        size[n++] = b.size();
    }
};

}  // namespace

TEST(NetNoAllocation, ReceivePollOfferAndDeliverDoNotAllocate) {
    Key key;
    NodeConfig ca, cb;
    ca.robot = 1;
    ca.session = 11;
    cb.robot = 2;
    cb.session = 22;
    for (NodeConfig* c : {&ca, &cb}) {
        c->capacity[0] = c->capacity[1] = c->capacity[2] = 512;
        c->capacity[3] = 8;
        c->announce_interval_ms = 100;
    }
    auto a = std::make_unique<Node>(ca, key);
    auto b = std::make_unique<Node>(cb, key);
    std::vector<std::vector<std::uint8_t>> pixels;
    for (std::uint32_t f = 0; f < 400; ++f) pixels.push_back(nettest::make_pixels(600, f));
    auto wire_ab = std::make_unique<Wire>();
    auto wire_ba = std::make_unique<Wire>();
    std::size_t delivered = 0;
    auto frame = [&](std::uint32_t f, std::int64_t now) {
        for (Node* n : {a.get(), b.get()}) {
            if (f >= 300) break;  // the last frames only repair losses
            const auto r = n->robot();
            n->offer(nettest::make_template(r, f, pixels[f]));
            n->offer(nettest::make_experience(r, f));
            n->offer(nettest::make_link(r, f));
        }
        for (std::int64_t t = now; t < now + 100; t += 10) {
            a->poll(t, [&](const Endpoint*, std::span<const std::uint8_t> d) { wire_ab->push(d); });
            b->poll(t, [&](const Endpoint*, std::span<const std::uint8_t> d) { wire_ba->push(d); });
            for (std::size_t i = 0; i < wire_ab->n; ++i)
                b->receive(std::span(wire_ab->data[i]).first(wire_ab->size[i]), Endpoint{1, 1}, t);
            for (std::size_t i = 0; i < wire_ba->n; ++i)
                a->receive(std::span(wire_ba->data[i]).first(wire_ba->size[i]), Endpoint{2, 1}, t);
            wire_ab->n = wire_ba->n = 0;
            a->take_received([&](const Delta&) { ++delivered; });
            b->take_received([&](const Delta&) { ++delivered; });
        }
    };
    std::int64_t now = 0;
    for (std::uint32_t f = 0; f < 50; ++f, now += 100) frame(f, now);  // warm-up
    const long allocations =
        ratslam::testing::allocations_in([&] {
            for (std::uint32_t f = 50; f < 350; ++f, now += 100) frame(f, now);
        });
    EXPECT_EQ(allocations, 0);
    EXPECT_EQ(delivered, 2u * 3u * 300u);
    EXPECT_EQ(a->digest(), b->digest());
    EXPECT_GT(a->counters().pulls_served + b->counters().pulls_served, 0u);  // the losses were repaired
}
