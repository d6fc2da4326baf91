// CAN frame parsing, counter wrap-around, and the SocketCAN set-up against a
// fake socket; a real vcan0 test when the interface exists.
#include <gtest/gtest.h>
#include <linux/can/raw.h>
#include <net/if.h>
#include <sys/ioctl.h>
#include <unistd.h>

#include <deque>

#include "fake_sys.hpp"
#include "ratslam_drivers/can_encoders.hpp"

namespace ratslam::drivers {
namespace {

can_frame frame(std::uint32_t id, std::initializer_list<std::uint8_t> bytes) {
    can_frame f{};
    f.can_id = id;
    f.len = static_cast<std::uint8_t>(bytes.size());
    std::copy(bytes.begin(), bytes.end(), f.data);
    return f;
}

CanCounterField field(std::uint32_t id, unsigned offset, unsigned width, bool big_endian,
                      bool is_signed) {
    CanCounterField f;
    f.id = id;
    f.offset = offset;
    f.width = width;
    f.big_endian = big_endian;
    f.is_signed = is_signed;
    return f;
}

TEST(CanParse, ReadsTheConfiguredBytesInEitherOrder) {
    const can_frame f = frame(0x123, {0xAA, 0x12, 0x34, 0x56, 0x78, 0xBB});
    std::int64_t v = 0;
    ASSERT_TRUE(parse_counter(field(0x123, 1, 2, false, false), f, v));
    EXPECT_EQ(v, 0x3412);
    ASSERT_TRUE(parse_counter(field(0x123, 1, 2, true, false), f, v));
    EXPECT_EQ(v, 0x1234);
    ASSERT_TRUE(parse_counter(field(0x123, 1, 4, true, false), f, v));
    EXPECT_EQ(v, 0x12345678);
    ASSERT_TRUE(parse_counter(field(0x123, 5, 1, false, false), f, v));
    EXPECT_EQ(v, 0xBB);
}

TEST(CanParse, SignedFieldsAreSignExtended) {
    const can_frame f = frame(0x10, {0xFE, 0xFF, 0xFF, 0xFF});
    std::int64_t v = 0;
    ASSERT_TRUE(parse_counter(field(0x10, 0, 2, false, true), f, v));
    EXPECT_EQ(v, -2);
    ASSERT_TRUE(parse_counter(field(0x10, 0, 2, false, false), f, v));
    EXPECT_EQ(v, 0xFFFE);
    ASSERT_TRUE(parse_counter(field(0x10, 0, 4, false, true), f, v));
    EXPECT_EQ(v, -2);
}

TEST(CanParse, OtherIdsRemoteShortAndErrorFramesAreNotTheField) {
    std::int64_t v = 0;
    const CanCounterField f = field(0x123, 2, 2, false, false);
    EXPECT_FALSE(parse_counter(f, frame(0x124, {1, 2, 3, 4}), v));
    EXPECT_FALSE(parse_counter(f, frame(0x123, {1, 2, 3}), v));  // too short
    EXPECT_FALSE(parse_counter(f, frame(0x123 | CAN_RTR_FLAG, {1, 2, 3, 4}), v));
    EXPECT_FALSE(parse_counter(f, frame(0x123 | CAN_ERR_FLAG, {1, 2, 3, 4}), v));
    // An extended frame with the same number is another id.
    EXPECT_FALSE(parse_counter(f, frame(0x123 | CAN_EFF_FLAG, {1, 2, 3, 4}), v));
    CanCounterField ext = f;
    ext.extended = true;
    EXPECT_TRUE(parse_counter(ext, frame(0x123 | CAN_EFF_FLAG, {1, 2, 3, 4}), v));
}

TEST(CanParse, UnusableFieldsAreNamed) {
    EXPECT_EQ(check(field(0x123, 6, 2, false, false), "left"), "");
    EXPECT_NE(check(field(0x123, 7, 2, false, false), "left").find("left: offset 7"), std::string::npos);
    EXPECT_NE(check(field(0x123, 0, 5, false, false), "right").find("right: width 5"), std::string::npos);
    EXPECT_NE(check(field(0x800, 0, 2, false, false), "left").find("11 bits"), std::string::npos);
}

TEST(WheelCount, ARunningCounterIsUnwrappedAcrossItsWidth) {
    WheelCount c(field(0x1, 0, 2, false, false));
    for (std::int64_t v : {65530, 65535, 4, 10}) c.report(v);  // +5, +5 (wrap), +6
    EXPECT_EQ(c.total(), 16);
    for (std::int64_t v : {2, 65533}) c.report(v);  // -8, -5 (wrap backwards)
    EXPECT_EQ(c.total(), 3);
}

TEST(WheelCount, ASignedRunningCounterWrapsTheSameWay) {
    WheelCount c(field(0x1, 0, 1, false, true));
    for (std::int64_t v : {120, 127, -126}) c.report(v);  // +7, +3 through the sign change
    EXPECT_EQ(c.total(), 10);
}

TEST(WheelCount, DeltaReportsAreSummed) {
    CanCounterField f = field(0x1, 0, 2, false, true);
    f.is_delta = true;
    WheelCount c(f);
    for (std::int64_t v : {5, -2, 7}) c.report(v);
    EXPECT_EQ(c.total(), 10);  // the first report counts too: it is motion, not a reference
}

// A CAN_RAW socket played at the system-call boundary.
class FakeCan : public testing::FakeSys {
public:
    std::deque<can_frame> incoming;
    std::vector<can_filter> filters;
    int bound_ifindex = 0;
    int type = 0;
    int fd = -1;

    int socket(int domain, int t, int protocol) override {
        log.push_back("socket");
        if (domain != PF_CAN || protocol != CAN_RAW) return -EAFNOSUPPORT;
        type = t;
        fd = new_fd();
        open_fds[fd] = "can";
        return fd;
    }
    int ioctl(int f, unsigned long request, void* arg) override {
        log.push_back("SIOCGIFINDEX");
        if (f != fd || request != SIOCGIFINDEX) return -EINVAL;
        auto* ifr = static_cast<ifreq*>(arg);
        if (std::string(ifr->ifr_name) != "can0") return -ENODEV;
        ifr->ifr_ifindex = 7;
        return 0;
    }
    int bind(int f, const sockaddr* addr, socklen_t) override {
        log.push_back("bind");
        if (f != fd) return -EBADF;
        sockaddr_can can{};  // copied: sockaddr is less aligned than sockaddr_can on 32-bit ARM
        std::memcpy(&can, addr, sizeof can);
        bound_ifindex = can.can_ifindex;
        return 0;
    }
    int setsockopt(int, int level, int name, const void* value, socklen_t length) override {
        log.push_back("setsockopt");
        if (level != SOL_CAN_RAW || name != CAN_RAW_FILTER) return -ENOPROTOOPT;
        const auto* f = static_cast<const can_filter*>(value);
        filters.assign(f, f + length / sizeof(can_filter));
        return 0;
    }

protected:
    ssize_t read_device(int f, void* buf, std::size_t count) override {
        if (f != fd || count != sizeof(can_frame)) return -EINVAL;
        if (incoming.empty()) return -EAGAIN;
        std::memcpy(buf, &incoming.front(), sizeof(can_frame));
        incoming.pop_front();
        return static_cast<ssize_t>(sizeof(can_frame));
    }
};

CanEncoderConfig one_frame_config() {
    CanEncoderConfig c;
    c.interface = "can0";
    c.left = field(0x201, 0, 4, false, true);   // both wheels in one frame
    c.right = field(0x201, 4, 4, false, true);
    return c;
}

TEST(CanEncoderOdometry, OpensANonBlockingRawSocketBoundAndFilteredToTheIds) {
    FakeCan can;
    CanEncoderOdometry odo(can, {1000.0, 1000.0, 0.25});
    std::string error;
    ASSERT_TRUE(odo.open(one_frame_config(), error)) << error;
    EXPECT_EQ(can.log, (std::vector<std::string>{"socket", "SIOCGIFINDEX", "bind", "setsockopt"}));
    EXPECT_TRUE(can.type & SOCK_NONBLOCK);
    EXPECT_EQ(can.bound_ifindex, 7);
    ASSERT_EQ(can.filters.size(), 2u);
    EXPECT_EQ(can.filters[0].can_id, 0x201u);
    EXPECT_EQ(odo.poll_fd(), can.fd);
}

TEST(CanEncoderOdometry, AMissingInterfaceIsRefusedNamingIt) {
    FakeCan can;
    CanEncoderOdometry odo(can, {1000.0, 1000.0, 0.25});
    CanEncoderConfig c = one_frame_config();
    c.interface = "can9";
    std::string error;
    EXPECT_FALSE(odo.open(c, error));
    EXPECT_EQ(error.rfind("can9: no such CAN interface", 0), 0u) << error;
    EXPECT_TRUE(can.open_fds.empty());  // the socket was closed again
}

TEST(CanEncoderOdometry, AnUnusableFieldIsRefusedBeforeAnySocket) {
    FakeCan can;
    CanEncoderOdometry odo(can, {1000.0, 1000.0, 0.25});
    CanEncoderConfig c = one_frame_config();
    c.right.offset = 6;
    std::string error;
    EXPECT_FALSE(odo.open(c, error));
    EXPECT_NE(error.find("right: offset 6"), std::string::npos) << error;
    EXPECT_TRUE(can.log.empty());
}

TEST(CanEncoderOdometry, FramesDrainedBecomeWheelCountsAndMotion) {
    FakeCan can;
    CanEncoderOdometry odo(can, {1000.0, 1000.0, 0.25});
    std::string error;
    ASSERT_TRUE(odo.open(one_frame_config(), error)) << error;
    can.incoming = {frame(0x201, {0x10, 0, 0, 0, 0x10, 0, 0, 0}), frame(0x300, {1, 2}),
                    frame(0x201, {0x74, 0, 0, 0, 0xD8, 0, 0, 0})};
    odo.motion_until(0.0);
    ASSERT_TRUE(odo.drain());
    EXPECT_EQ(odo.left_total(), 100);   // 0x10 -> 0x74
    EXPECT_EQ(odo.right_total(), 200);  // 0x10 -> 0xD8
    EXPECT_EQ(odo.stats().frames, 3u);
    EXPECT_EQ(odo.stats().used, 2u);
    const Motion m = odo.motion_until(1.0);
    EXPECT_DOUBLE_EQ(m.vtrans, 0.15);
    EXPECT_DOUBLE_EQ(m.vrot, 0.1 / 0.25);
}

TEST(CanEncoderOdometry, ADrainReadsABoundedNumberOfFrames) {
    FakeCan can;
    CanEncoderOdometry odo(can, {1000.0, 1000.0, 0.25});
    std::string error;
    ASSERT_TRUE(odo.open(one_frame_config(), error)) << error;
    for (int i = 0; i < CanEncoderOdometry::kMaxFramesPerDrain + 5; ++i)
        can.incoming.push_back(frame(0x300, {1}));
    ASSERT_TRUE(odo.drain());
    EXPECT_EQ(can.incoming.size(), 5u);
}

// Real SocketCAN: needs a vcan0 interface (modprobe vcan; ip link add vcan0 type vcan; ip link set up vcan0).
TEST(CanEncoderOdometryHardware, ReadsAFrameSentOnVcan0) {
    if (if_nametoindex("vcan0") == 0) GTEST_SKIP() << "no vcan0 interface";
    CanEncoderOdometry odo(real_sys(), {1000.0, 1000.0, 0.25});
    CanEncoderConfig c = one_frame_config();
    c.interface = "vcan0";
    std::string error;
    ASSERT_TRUE(odo.open(c, error)) << error;
    const int tx = ::socket(PF_CAN, SOCK_RAW, CAN_RAW);
    ASSERT_GE(tx, 0);
    sockaddr_can addr{};
    addr.can_family = AF_CAN;
    addr.can_ifindex = static_cast<int>(if_nametoindex("vcan0"));
    ASSERT_EQ(::bind(tx, reinterpret_cast<sockaddr*>(&addr), sizeof addr), 0);
    for (std::uint8_t v : {1, 11}) {
        const can_frame f = frame(0x201, {v, 0, 0, 0, v, 0, 0, 0});
        ASSERT_EQ(::write(tx, &f, sizeof f), static_cast<ssize_t>(sizeof f));
    }
    ::close(tx);
    pollfd p{odo.poll_fd(), POLLIN, 0};
    ASSERT_EQ(::poll(&p, 1, 2000), 1);
    ASSERT_TRUE(odo.drain());
    EXPECT_EQ(odo.left_total(), 10);
}

}  // namespace
}  // namespace ratslam::drivers
