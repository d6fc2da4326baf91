#include <gtest/gtest.h>

#include <chrono>
#include <thread>

#include "net_test_util.hpp"
#include "ratslam/net/udp_socket.hpp"

using namespace ratslam;
using namespace ratslam::net;

namespace {

std::int64_t now_ms() {
    using namespace std::chrono;
    return duration_cast<milliseconds>(steady_clock::now().time_since_epoch()).count();
}

NodeConfig cfg(std::uint16_t robot) {
    NodeConfig c;
    c.robot = robot;
    c.session = 1000 + robot;
    c.capacity[0] = c.capacity[1] = c.capacity[2] = 64;
    c.capacity[3] = 4;
    c.announce_interval_ms = 50;
    return c;
}

}  // namespace

TEST(NetUdp, ParseEndpoint) {
    Endpoint e;
    ASSERT_TRUE(parse_endpoint("127.0.0.1:4000", e));
    EXPECT_EQ(e.addr, 0x7F000001u);
    EXPECT_EQ(e.port, 4000);
    EXPECT_FALSE(parse_endpoint("127.0.0.1", e));
    EXPECT_FALSE(parse_endpoint("127.0.0.1:0", e));
    EXPECT_FALSE(parse_endpoint("300.0.0.1:5", e));
    EXPECT_FALSE(parse_endpoint("1.2.3.4:5x", e));
}

TEST(NetUdp, TwoNodesOverLoopbackWithAStaticPeerList) {
    Key key;
    for (std::size_t i = 0; i < kKeySize; ++i) key.bytes[i] = static_cast<std::uint8_t>(3 * i);
    UdpTransport ta, tb;
    UdpConfig ca, cb;
    ca.bind_address = cb.bind_address = "127.0.0.1";
    ca.port = cb.port = 0;  // any free port
    ca.multicast = cb.multicast = false;
    std::string err;
    ASSERT_TRUE(ta.open(ca, err)) << err;
    ASSERT_TRUE(tb.open(cb, err)) << err;
    // Reopened on the same ports, each the other's static peer.
    ca.port = ta.local().port;
    cb.port = tb.local().port;
    ca.static_peers = {tb.local()};
    cb.static_peers = {ta.local()};
    ASSERT_TRUE(ta.open(ca, err)) << err;
    ASSERT_TRUE(tb.open(cb, err)) << err;
    Node a(cfg(1), key), b(cfg(2), key);
    std::vector<std::vector<std::uint8_t>> px;
    for (std::uint32_t s = 0; s < 20; ++s) {
        px.push_back(nettest::make_pixels(600, s));
        ASSERT_EQ(a.offer(nettest::make_template(1, s, px.back())), Error::Ok);
        ASSERT_EQ(a.offer(nettest::make_experience(1, s)), Error::Ok);
        ASSERT_EQ(b.offer(nettest::make_link(2, s)), Error::Ok);
    }
    const std::int64_t start = now_ms();
    while (now_ms() - start < 5000 && (a.digest() != b.digest() || a.held_total() != 60)) {
        ta.flush(a, now_ms());
        tb.flush(b, now_ms());
        ta.wait_readable(5);
        ta.pump(a, now_ms());
        tb.pump(b, now_ms());
    }
    EXPECT_EQ(a.held_total(), 60u);
    EXPECT_EQ(a.digest(), b.digest());
    EXPECT_EQ(a.counters().total_drops(), 0u);
    EXPECT_EQ(b.counters().total_drops(), 0u);
    EXPECT_EQ(ta.send_errors(), 0u);
    std::printf("loopback: converged in %lld ms\n", static_cast<long long>(now_ms() - start));
}

TEST(NetUdp, MulticastJoinsTheLocalLinkGroup) {
    UdpTransport t;
    UdpConfig c;
    c.port = 0;
    std::string err;
    if (!t.open(c, err)) GTEST_SKIP() << "no multicast here: " << err;
    EXPECT_GE(t.fd(), 0);
}

TEST(NetUdp, TheMulticastInterfaceIsNamedByAddressOrByName) {
    UdpConfig c;
    c.port = 0;
    std::string err;
    {
        UdpTransport t;
        c.multicast_interface = "127.0.0.1";
        if (!t.open(c, err)) GTEST_SKIP() << "no multicast on loopback here: " << err;
    }
    {
        UdpTransport t;
        c.multicast_interface = "lo";
        EXPECT_TRUE(t.open(c, err)) << err;
    }
    UdpTransport t;
    c.multicast_interface = "nosuchif9";
    EXPECT_FALSE(t.open(c, err));
    EXPECT_NE(err.find("'nosuchif9'"), std::string::npos) << err;
    EXPECT_LT(t.fd(), 0) << "nothing left open";
}
