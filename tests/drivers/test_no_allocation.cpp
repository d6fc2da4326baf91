// Counts heap allocations in the drivers' per-frame paths: once a driver is
// set up, reading a frame, draining encoder events or CAN frames, reading the
// compass and recording a frame must not allocate.
#include <gtest/gtest.h>
#include <linux/can.h>
#include <unistd.h>

#include <filesystem>

#include "counting_allocator.hpp"
#include "fake_v4l2.hpp"
#include "ratslam_drivers/can_encoders.hpp"
#include "ratslam_drivers/encoders.hpp"
#include "ratslam_drivers/recorder.hpp"
#include "ratslam_drivers/v4l2_camera.hpp"

namespace ratslam::drivers {
namespace {

using ratslam::testing::allocations_in;

TEST(NoAllocation, TheCounterSeesAnAllocation) {
    static int* volatile sink;  // volatile: the compiler may not drop the new/delete pair
    EXPECT_GT(allocations_in([] {
                  sink = new int(1);
                  delete sink;
              }),
              0);
}

TEST(NoAllocation, CameraFrameLoopIncludingDropsAndAnUnplug) {
    testing::FakeV4l2 dev;
    dev.logging = false;
    dev.armed_ns.reserve(8);  // the fake's own record of the retry timer
    V4l2Config c;
    c.device = dev.path;
    c.width = 64;
    c.height = 48;
    c.format = PixelFormat::kYuyv;
    c.buffers = 3;
    V4l2Camera cam(dev, c);
    std::string error;
    ASSERT_TRUE(cam.open(error)) << error;
    GreyFrame frame;
    frame.allocate(cam.width(), cam.height());
    const std::vector<std::uint8_t> payload(64 * 48 * 2, 100);
    long during = 0;
    for (std::uint32_t seq = 0; seq < 300; seq += 1 + seq % 3) {  // with sequence gaps
        ASSERT_TRUE(dev.deliver(payload, seq));
        during += allocations_in([&] { EXPECT_EQ(cam.read(frame), ReadResult::kFrame); });
        during += allocations_in([&] { EXPECT_EQ(cam.read(frame), ReadResult::kNone); });
    }
    dev.unplug();
    during += allocations_in([&] { EXPECT_EQ(cam.read(frame), ReadResult::kDisconnected); });
    EXPECT_EQ(during, 0);
    EXPECT_GT(cam.stats().dropped, 0u);
}

class Edges final : public EdgeEventSource {
public:
    EdgeEvent events[4096];
    int size = 0, next = 0;
    std::string error;
    int poll_fd() const override { return 3; }
    int read_events(EdgeEvent* out, int max) override {
        int n = 0;
        while (n < max && next < size) out[n++] = events[next++];
        return n;
    }
    bool initial_level(EncoderLine) const override { return false; }
    const std::string& last_error() const override { return error; }
};

TEST(NoAllocation, EncoderDrainAndMotion) {
    Edges edges;
    bool a = false, b = false;
    for (int i = 0; i < 4000; ++i) {  // a forward walk on the left wheel
        const bool on_a = i % 2 == 0;
        bool& level = on_a ? a : b;
        level = !level;
        edges.events[edges.size++] = {i, static_cast<std::uint8_t>(on_a ? kLeftA : kLeftB), level};
    }
    EncoderOdometry odo(edges, {1000.0, 1000.0, 0.25});
    const long during = allocations_in([&] {
        for (int i = 0; i < 10; ++i) {
            odo.drain();
            odo.motion_until(i * 0.1);
        }
    });
    EXPECT_EQ(during, 0);
    EXPECT_EQ(odo.left().count, 4000);
}

class CanFrames final : public testing::FakeSys {
public:
    int fd = 9;
    int remaining = 1000;
    int socket(int, int, int) override { return fd; }
    int ioctl(int, unsigned long, void*) override { return 0; }
    int bind(int, const sockaddr*, socklen_t) override { return 0; }
    int setsockopt(int, int, int, const void*, socklen_t) override { return 0; }

protected:
    ssize_t read_device(int, void* buf, std::size_t) override {
        if (remaining == 0) return -EAGAIN;
        can_frame f{};
        f.can_id = 0x201;
        f.len = 8;
        f.data[0] = static_cast<std::uint8_t>(remaining--);
        std::memcpy(buf, &f, sizeof f);
        return static_cast<ssize_t>(sizeof f);
    }
};

TEST(NoAllocation, CanDrainAndMotion) {
    CanFrames can;
    CanEncoderOdometry odo(can, {1000.0, 1000.0, 0.25});
    CanEncoderConfig c;
    c.left.id = c.right.id = 0x201;
    c.right.offset = 4;
    std::string error;
    ASSERT_TRUE(odo.open(c, error)) << error;
    const long during = allocations_in([&] {
        for (int i = 0; i < 6; ++i) {
            EXPECT_TRUE(odo.drain());
            odo.motion_until(i * 0.1);
        }
    });
    EXPECT_EQ(during, 0);
    EXPECT_EQ(odo.stats().frames, 1000u);
}

TEST(NoAllocation, RecordingAFrame) {
    const auto dir = std::filesystem::temp_directory_path() /
                     ("ratslam-noalloc-rec-" + std::to_string(::getpid()));
    std::filesystem::remove_all(dir);
    DatasetRecorder rec;
    std::string error;
    ASSERT_TRUE(rec.open(dir.string(), 16, 8, 50, error)) << error;
    GreyFrame frame;
    frame.allocate(16, 8);
    const long during = allocations_in([&] {
        for (int i = 0; i < 50; ++i) {
            frame.t = i * 0.1;
            EXPECT_EQ(rec.add(frame, {0.1, 0.0}), RecordResult::kOk);
        }
    });
    EXPECT_EQ(during, 0);
    ASSERT_TRUE(rec.finish(error)) << error;
    std::filesystem::remove_all(dir);
}

}  // namespace
}  // namespace ratslam::drivers
