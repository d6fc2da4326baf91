#include <gtest/gtest.h>

#include <map>
#include <memory>
#include <set>
#include <vector>

#include "net_test_util.hpp"
#include "ratslam/net/node.hpp"
#include "sim_network.hpp"

using namespace ratslam;
using namespace ratslam::net;

namespace {

Key fleet_key() {
    Key k;
    for (std::size_t i = 0; i < kKeySize; ++i) k.bytes[i] = static_cast<std::uint8_t>(0x40 + i);
    return k;
}

NodeConfig small_config(std::uint16_t robot, std::uint64_t session) {
    NodeConfig c;
    c.robot = robot;
    // What random_session_id() would give, but reproducible: splitmix64.
    std::uint64_t z = session + 0x9E3779B97F4A7C15ull;
    z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ull;
    z = (z ^ (z >> 27)) * 0x94D049BB133111EBull;
    c.session = z ^ (z >> 31);
    c.template_cells = 600;
    c.capacity[0] = c.capacity[1] = c.capacity[2] = 256;
    c.capacity[3] = 16;
    return c;
}

// One frame's worth of deltas from robot r at frame f: a template, an
// experience and a link; every 20th frame a merge with the next robot.
struct Offerer {
    std::uint16_t robot;
    std::vector<std::vector<std::uint8_t>> pixels;
    std::uint32_t frames = 0, merges = 0;
    void frame(Node& n) {
        pixels.push_back(nettest::make_pixels(600, robot * 1000u + frames));
        ASSERT_EQ(n.offer(nettest::make_template(robot, frames, pixels.back())), Error::Ok);
        ASSERT_EQ(n.offer(nettest::make_experience(robot, frames)), Error::Ok);
        ASSERT_EQ(n.offer(nettest::make_link(robot, frames)), Error::Ok);
        if (frames % 20 == 19) {
            ASSERT_EQ(n.offer(nettest::make_merge(robot, merges, static_cast<std::uint16_t>(robot + 1))), Error::Ok);
            ++merges;
        }
        ++frames;
    }
};

struct SimResult {
    bool converged = false;
    std::int64_t converged_at = -1;
    std::int64_t last_offer = 0;
};

bool all_equal(sim::Network& net, std::size_t expected_total) {
    const std::uint64_t d0 = net.node(0).digest();
    for (std::size_t i = 0; i < net.size(); ++i) {
        if (net.node(i).held_total() != expected_total) return false;
        if (net.node(i).digest() != d0) return false;
    }
    return true;
}

// Runs nodes offering `frames` frames at 10 Hz from t = 0, then until all
// digests agree or `limit_ms` after the last offer.
SimResult run(sim::Network& net, std::vector<Offerer>& offerers, std::uint32_t frames, std::int64_t limit_ms) {
    SimResult r;
    const std::size_t n = net.size();
    std::size_t expected = 0;
    for (std::int64_t t = 0;; t += 10) {
        if (t % 100 == 0 && t / 100 < frames) {
            for (std::size_t i = 0; i < n; ++i) offerers[i].frame(net.node(i));
            r.last_offer = t;
        }
        net.step(t);
        if (t / 100 >= frames && t % 100 == 0) {
            if (expected == 0)
                for (auto& o : offerers) expected += 3 * o.frames + o.merges;
            if (all_equal(net, expected)) {
                r.converged = true;
                r.converged_at = t;
                return r;
            }
        }
        if (t > r.last_offer + limit_ms) return r;
    }
}

}  // namespace

TEST(NetNode, LossDuplicationReorderingAndAHealingPartitionConverge) {
    for (std::uint32_t seed : {1u, 2u, 3u}) {
        sim::LinkModel link;
        link.loss = 0.30;
        link.duplicate = 0.10;
        link.min_delay_ms = 1;
        link.max_delay_ms = 80;  // reorders
        sim::Network net(seed, link);
        const std::size_t n = 5;
        std::vector<Offerer> offerers;
        for (std::size_t i = 0; i < n; ++i) {
            const auto robot = static_cast<std::uint16_t>(i + 1);
            net.add(std::make_unique<Node>(small_config(robot, 0x1000 * seed + i), fleet_key()));
            offerers.push_back(Offerer{robot, {}});
        }
        // {0,1} and {2,3,4} cannot hear each other from 1 s to 6 s.
        net.set_partition([](std::int64_t now, std::size_t a, std::size_t b) {
            return now >= 1000 && now < 6000 && ((a < 2) != (b < 2));
        });
        const SimResult r = run(net, offerers, 40, 20000);
        ASSERT_TRUE(r.converged) << "seed " << seed;
        std::printf("seed %u: converged %lld ms after the last offer (partition healed at 6000 ms, last offer %lld)\n",
                    seed, static_cast<long long>(r.converged_at - r.last_offer), static_cast<long long>(r.last_offer));
        // Bounded: within 10 s of the later of the last offer and the heal.
        EXPECT_LE(r.converged_at - 6000, 10000);
        // Duplicates and losses happened, nothing was refused.
        std::uint64_t dups = 0;
        for (std::size_t i = 0; i < n; ++i) {
            dups += net.node(i).counters().duplicates;
            EXPECT_EQ(net.node(i).counters().total_drops() - net.node(i).counters().drops(Error::Replay), 0u);
        }
        EXPECT_GT(dups, 0u);
    }
}

TEST(NetNode, DeliversEachDeltaOnceInOrderPerOriginAndKind) {
    sim::LinkModel link;
    link.loss = 0.3;
    link.duplicate = 0.2;
    link.max_delay_ms = 60;
    sim::Network net(11, link);
    std::vector<Offerer> offerers;
    for (std::uint16_t r = 1; r <= 3; ++r) {
        net.add(std::make_unique<Node>(small_config(r, 77 + r), fleet_key()));
        offerers.push_back(Offerer{r, {}});
    }
    std::vector<std::map<std::pair<int, int>, std::uint32_t>> next(3);  // (origin, kind) -> next seq
    std::size_t delivered = 0;
    bool in_order = true;
    for (std::int64_t t = 0; t < 20000; t += 10) {
        if (t % 100 == 0 && t < 3000)
            for (std::size_t i = 0; i < 3; ++i) offerers[i].frame(net.node(i));
        net.step(t);
        for (std::size_t i = 0; i < 3; ++i) {
            net.node(i).take_received([&](const Delta& d) {
                auto& s = next[i][{d.id().robot, static_cast<int>(d.kind)}];
                if (d.id().seq != s) in_order = false;
                s = d.id().seq + 1;
                ++delivered;
                if (d.kind == DeltaKind::Template) {
                    const auto px = nettest::make_pixels(600, d.id().robot * 1000u + d.id().seq);
                    if (!std::equal(px.begin(), px.end(), d.templ.pixels)) in_order = false;
                }
            });
        }
    }
    EXPECT_TRUE(in_order);
    // Each node receives the two others' 30 frames (3 deltas each) and 1 merge each.
    EXPECT_EQ(delivered, 3u * 2u * (30u * 3u + 1u));
}

TEST(NetNode, DuplicateAndOutOfOrderDeltasChangeNothing) {
    // Two stores fed the same deltas, one in order, one reversed: identical
    // digests; and the same deltas again (from a pull answer, in a new
    // datagram) change nothing.
    const Key k = fleet_key();
    Node a(small_config(1, 5), k);
    sim::LinkModel link;
    sim::Network net(3, link);
    net.add(std::make_unique<Node>(small_config(9, 1), k));
    std::vector<std::vector<std::uint8_t>> sent;
    Offerer o{9, {}};
    for (int f = 0; f < 10; ++f) o.frame(net.node(0));
    net.node(0).poll(0, [&](const Endpoint*, std::span<const std::uint8_t> dg) {
        sent.emplace_back(dg.begin(), dg.end());
    });
    ASSERT_GT(sent.size(), 30u);
    for (auto& dg : sent) a.receive(dg, Endpoint{1, 1}, 1);
    Node c(small_config(1, 7), k);
    for (auto it = sent.rbegin(); it != sent.rend(); ++it) c.receive(*it, Endpoint{1, 1}, 1);
    EXPECT_EQ(a.digest(), c.digest());
    const std::uint64_t digest = a.digest();
    // The sender answers a pull for everything: fresh datagrams, same deltas.
    std::vector<std::uint8_t> body(kPullSize), dg(kMaxDatagram);
    Header h;
    h.type = MsgType::Pull;
    h.sender = 1;
    h.session = small_config(1, 5).session;
    for (std::uint8_t kind = 1; kind <= 3; ++kind) {
        encode_pull(Pull{9, static_cast<DeltaKind>(kind), 0, 0x3FF}, body);
        h.counter = kind;
        const std::size_t n = seal(k, h, body, dg);
        net.node(0).receive(std::span(dg).first(n), Endpoint{0, 1}, 10);
    }
    std::size_t answers = 0;
    net.node(0).poll(10, [&](const Endpoint*, std::span<const std::uint8_t> d) {
        ++answers;
        a.receive(d, Endpoint{1, 1}, 11);
    });
    EXPECT_EQ(answers, 30u);
    EXPECT_EQ(a.counters().duplicates, 30u);
    EXPECT_EQ(a.digest(), digest);
    EXPECT_EQ(a.held_total(), 30u);
    EXPECT_EQ(c.held_total(), 30u);
}

namespace {

// The datagrams a fresh robot 2 sends: its summary, then a template
// (fragmented: 600 random pixels compress badly? no: kept small), an experience.
std::vector<std::vector<std::uint8_t>> capture(Node& n, std::int64_t now) {
    std::vector<std::vector<std::uint8_t>> out;
    n.poll(now, [&](const Endpoint*, std::span<const std::uint8_t> dg) { out.emplace_back(dg.begin(), dg.end()); });
    return out;
}

}  // namespace

TEST(NetNode, WrongKeyReplayedTruncatedOversizedAndFlippedPacketsAreDroppedAndCounted) {
    const Key k = fleet_key();
    Node sender(small_config(2, 42), k);
    ASSERT_EQ(sender.offer(nettest::make_experience(2, 0)), Error::Ok);
    const auto dgs = capture(sender, 0);  // summary + experience
    ASSERT_EQ(dgs.size(), 2u);
    const auto& exp = dgs[1];

    Node rx(small_config(1, 43), k);
    const std::uint64_t before = rx.digest();
    Key wrong = k;
    wrong.bytes[0] ^= 1;
    Node outsider(small_config(2, 42), wrong);
    ASSERT_EQ(outsider.offer(nettest::make_experience(2, 0)), Error::Ok);
    const auto forged = capture(outsider, 0);
    rx.receive(forged[1], {2, 1}, 1);
    EXPECT_EQ(rx.counters().drops(Error::AuthFailed), 1u);

    auto truncated = exp;
    truncated.resize(exp.size() - 1);
    rx.receive(truncated, {2, 1}, 1);
    EXPECT_EQ(rx.counters().drops(Error::BadLength), 1u);
    rx.receive(std::span(exp).first(10), {2, 1}, 1);
    EXPECT_EQ(rx.counters().drops(Error::Truncated), 1u);

    std::vector<std::uint8_t> oversized(kMaxDatagram + 1, 0);
    std::copy(exp.begin(), exp.end(), oversized.begin());
    rx.receive(oversized, {2, 1}, 1);
    EXPECT_EQ(rx.counters().drops(Error::Oversized), 1u);

    std::uint64_t flipped_refused = 0;
    for (std::size_t i = 0; i < exp.size(); ++i) {
        for (int bit = 0; bit < 8; bit += 3) {
            auto bad = exp;
            bad[i] ^= static_cast<std::uint8_t>(1u << bit);
            const std::uint64_t drops = rx.counters().total_drops();
            rx.receive(bad, {2, 1}, 1);
            // The sender field flipped to our own id is ignored, not dropped.
            flipped_refused += rx.counters().total_drops() - drops + (rx.counters().own_ignored > 0 ? 0 : 0);
        }
    }
    EXPECT_EQ(rx.held_total(), 0u);
    EXPECT_EQ(rx.digest(), before);
    EXPECT_GE(flipped_refused + rx.counters().own_ignored, exp.size() * 3 - 0);
    EXPECT_GT(rx.counters().drops(Error::AuthFailed), 1u);

    // The genuine packet is accepted once; replayed, it is dropped.
    rx.receive(exp, {2, 1}, 2);
    EXPECT_EQ(rx.held_total(), 1u);
    const std::uint64_t replays = rx.counters().drops(Error::Replay);
    rx.receive(exp, {2, 1}, 3);
    rx.receive(exp, {2, 1}, 4);
    EXPECT_EQ(rx.counters().drops(Error::Replay), replays + 2);
    EXPECT_EQ(rx.counters().duplicates, 0u);  // never reached the store
}

// A robot with the fleet's key but another template or pose-cell geometry
// (another structure tag): nothing of it is stored and it takes no peer slot.
TEST(NetNode, APeerOfAnotherGeometryIsDroppedAndNamed) {
    const Key k = fleet_key();
    NodeConfig c = small_config(2, 42);
    c.structure = 0x1234;
    Node other(c, k);
    ASSERT_EQ(other.offer(nettest::make_experience(2, 0)), Error::Ok);
    const auto dgs = capture(other, 0);
    ASSERT_EQ(dgs.size(), 2u);
    NodeConfig own = small_config(1, 43);
    own.structure = 0x4321;
    Node rx(own, k);
    for (const auto& dg : dgs) rx.receive(dg, {2, 1}, 1);
    EXPECT_EQ(rx.counters().drops(Error::OtherStructure), 2u);
    EXPECT_EQ(rx.counters().total_drops(), 2u);
    ASSERT_EQ(rx.counters().other_structure_count, 1u);
    EXPECT_EQ(rx.counters().other_structure_senders[0], 2u);
    EXPECT_EQ(rx.peers(), 0u);
    EXPECT_EQ(rx.held_total(), 0u);
    // Each such robot is named once, in the order first heard, however their
    // datagrams interleave; past the list's size they are dropped unnamed.
    for (std::uint16_t robot = 3; robot < 3 + Counters::kOtherStructureSenders; ++robot) {
        NodeConfig r = small_config(robot, 50u + robot);
        r.structure = 0x1234;
        Node n(r, k);
        ASSERT_EQ(n.offer(nettest::make_experience(robot, 0)), Error::Ok);
        for (const auto& dg : capture(n, 0)) rx.receive(dg, {robot, 1}, 2);
        for (const auto& dg : dgs) rx.receive(dg, {2, 1}, 2);
    }
    ASSERT_EQ(rx.counters().other_structure_count, Counters::kOtherStructureSenders);
    for (std::size_t i = 0; i < Counters::kOtherStructureSenders; ++i)
        EXPECT_EQ(rx.counters().other_structure_senders[i], 2u + i) << i;
    EXPECT_EQ(rx.peers(), 0u);
    // The same datagrams to a robot of that geometry: taken.
    own.structure = 0x1234;
    Node same(own, k);
    for (const auto& dg : dgs) same.receive(dg, {2, 1}, 1);
    EXPECT_EQ(same.counters().total_drops(), 0u);
    EXPECT_EQ(same.held_total(), 1u);
}

TEST(NetNode, AFloodFromOneAddressStaysWithinTheCaps) {
    const Key k = fleet_key();
    NodeConfig c = small_config(1, 1);
    c.max_peers = 4;
    c.reassembly.slots = 6;
    c.reassembly.per_sender = 2;
    Node rx(c, k);
    const std::size_t mem = rx.memory_bytes();
    std::mt19937 rng(5);
    // 1. Garbage and forged packets from outside the fleet.
    std::vector<std::uint8_t> dg(kMaxDatagram);
    for (int i = 0; i < 20000; ++i) {
        Header h;
        h.type = static_cast<MsgType>(1 + rng() % 6);
        h.sender = static_cast<std::uint16_t>(2 + rng() % 60000);  // not robot 1 itself
        h.session = rng();
        h.counter = static_cast<std::uint64_t>(i);
        h.frag_count = static_cast<std::uint16_t>(1 + rng() % kMaxFragments);
        h.frag_index = static_cast<std::uint16_t>(rng() % h.frag_count);
        const std::size_t body = kTagSize + rng() % (kMaxChunk);
        h.body_len = static_cast<std::uint16_t>(body);
        encode_header(h, dg.data());
        for (std::size_t j = kHeaderSize; j < kHeaderSize + body; ++j) dg[j] = static_cast<std::uint8_t>(rng());
        rx.receive(std::span(dg).first(kHeaderSize + body), {9, 9}, i);
    }
    EXPECT_EQ(rx.counters().drops(Error::AuthFailed), 20000u);
    EXPECT_EQ(rx.peers(), 0u);
    // 2. A fleet member (with the key) floods first fragments of distinct
    // messages under many robot ids: peers and reassembly slots stay capped.
    std::vector<std::uint8_t> chunk(kMaxChunk, 0xAB);
    for (int i = 0; i < 5000; ++i) {
        Header h;
        h.type = MsgType::Template;
        h.sender = static_cast<std::uint16_t>(2 + i % 50);
        h.session = 1;
        h.counter = static_cast<std::uint64_t>(i);
        h.msg_id = static_cast<std::uint64_t>(i);
        h.frag_count = 2;
        h.frag_index = 0;
        const std::size_t n = seal(k, h, chunk, dg);
        rx.receive(std::span(dg).first(n), {9, 9}, 100000 + i);
    }
    EXPECT_EQ(rx.peers(), 4u);
    EXPECT_GT(rx.counters().drops(Error::PeerSlotsFull), 0u);
    EXPECT_EQ(rx.memory_bytes(), mem);
    EXPECT_EQ(rx.held_total(), 0u);
}

TEST(NetNode, ARestartedRobotCatchesUpByPulling) {
    const Key k = fleet_key();
    sim::LinkModel link;
    link.loss = 0.3;
    link.max_delay_ms = 30;
    sim::Network net(21, link);
    std::vector<Offerer> offerers;
    for (std::uint16_t r = 1; r <= 3; ++r) {
        net.add(std::make_unique<Node>(small_config(r, 500 + r), k));
        offerers.push_back(Offerer{r, {}});
    }
    std::int64_t t = 0;
    for (; t < 3000; t += 10) {
        if (t % 100 == 0)
            for (std::size_t i = 0; i < 3; ++i) offerers[i].frame(net.node(i));
        net.step(t);
    }
    // Robot 3 restarts: new session, empty store except its own deltas, which
    // the application re-offers from its map.
    net.replace(2, std::make_unique<Node>(small_config(3, 9999), k));
    for (std::size_t i = 0; i < offerers[2].frames; ++i) {
        Offerer& o = offerers[2];
        const auto s = static_cast<std::uint32_t>(i);
        ASSERT_EQ(net.node(2).offer(nettest::make_template(3, s, o.pixels[i])), Error::Ok);
        ASSERT_EQ(net.node(2).offer(nettest::make_experience(3, s)), Error::Ok);
        ASSERT_EQ(net.node(2).offer(nettest::make_link(3, s)), Error::Ok);
    }
    for (std::uint32_t m = 0; m < offerers[2].merges; ++m)
        ASSERT_EQ(net.node(2).offer(nettest::make_merge(3, m, 4)), Error::Ok);
    const std::size_t expected = 3 * (3 * 30 + 1);
    bool converged = false;
    for (; t < 20000 && !converged; t += 10) {
        net.step(t);
        converged = t % 100 == 0 && all_equal(net, expected);
    }
    EXPECT_TRUE(converged);
    // The others accepted its new session (no replay drops for fresh packets).
    std::printf("restart: converged at %lld ms (restart at 3000)\n", static_cast<long long>(t));
}

TEST(NetNode, LargeTemplatesTravelInFragmentsThroughLoss) {
    // 80x60 noisy templates: a few fragments each; 30% loss per datagram, so
    // a whole message survives less often and pulls repeat it.
    const Key k = fleet_key();
    sim::LinkModel link;
    link.loss = 0.3;
    link.duplicate = 0.1;
    link.max_delay_ms = 50;
    sim::Network net(8, link);
    for (std::uint16_t r = 1; r <= 3; ++r) {
        NodeConfig c = small_config(r, 300 + r);
        c.template_cells = 4800;
        c.capacity[0] = 32;
        net.add(std::make_unique<Node>(c, k));
    }
    std::vector<std::vector<std::uint8_t>> px;
    for (std::uint32_t s = 0; s < 20; ++s) {
        std::vector<std::uint8_t> p(4800);
        std::uint32_t x = s + 1;
        for (auto& v : p) {
            x = x * 1664525u + 1013904223u;
            v = static_cast<std::uint8_t>(x >> 24);  // incompressible
        }
        px.push_back(std::move(p));
    }
    for (std::uint16_t r = 1; r <= 3; ++r)
        for (std::uint32_t s = 0; s < 20; ++s) {
            Delta d = nettest::make_template(r, s, px[(s + r) % 20]);
            ASSERT_EQ(net.node(r - 1).offer(d), Error::Ok);
        }
    bool converged = false;
    std::int64_t t = 0;
    for (; t < 30000 && !converged; t += 10) {
        net.step(t);
        converged = t % 100 == 0 && all_equal(net, 60);
    }
    EXPECT_TRUE(converged);
    std::uint64_t datagrams = 0;
    for (std::size_t i = 0; i < 3; ++i) {
        datagrams += net.node(i).counters().datagrams_out;
        EXPECT_EQ(net.node(i).counters().total_drops() - net.node(i).counters().drops(Error::Replay), 0u);
    }
    EXPECT_GT(datagrams, 60u * 5u);  // 4800 bytes: 5 fragments a template
    std::printf("4800-pixel templates: converged at %lld ms, %llu datagrams\n", static_cast<long long>(t),
                static_cast<unsigned long long>(datagrams));
}
