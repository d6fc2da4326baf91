// The V4L2 camera against a device played at the ioctl boundary.
#include <gtest/gtest.h>
#include <unistd.h>

#include <numeric>

#include "fake_v4l2.hpp"
#include "ratslam_drivers/v4l2_camera.hpp"

#ifdef RATSLAM_HAVE_TURBOJPEG
#include <turbojpeg.h>
#endif

namespace ratslam::drivers {
namespace {

using testing::FakeV4l2;

V4l2Config config_for(const FakeV4l2& dev, PixelFormat format, int w = 8, int h = 4) {
    V4l2Config c;
    c.device = dev.path;
    c.width = w;
    c.height = h;
    c.format = format;
    c.buffers = 3;
    return c;
}

std::vector<std::string> tail(const std::vector<std::string>& log, std::size_t from) {
    return {log.begin() + static_cast<std::ptrdiff_t>(from), log.end()};
}

// A GREY payload of w x h with `pad` junk bytes after each row; pixel (x, y) = base + 10y + x.
std::vector<std::uint8_t> grey_payload(int w, int h, int pad, int base) {
    std::vector<std::uint8_t> p;
    for (int y = 0; y < h; ++y) {
        for (int x = 0; x < w; ++x) p.push_back(static_cast<std::uint8_t>(base + 10 * y + x));
        for (int k = 0; k < pad; ++k) p.push_back(0xEE);
    }
    return p;
}

TEST(V4l2Camera, OpensWithTheStreamingIoctlSequence) {
    FakeV4l2 dev;
    V4l2Camera cam(dev, config_for(dev, PixelFormat::kGrey));
    std::string error;
    ASSERT_TRUE(cam.open(error)) << error;
    const std::vector<std::string> expected = {
        "timerfd_create", "open " + dev.path, "QUERYCAP", "S_FMT", "G_FMT", "REQBUFS",
        "QUERYBUF", "mmap", "QBUF", "QUERYBUF", "mmap", "QBUF", "QUERYBUF", "mmap", "QBUF",
        "STREAMON"};
    EXPECT_EQ(dev.log, expected);
    EXPECT_EQ(cam.width(), 8);
    EXPECT_EQ(cam.height(), 4);
    EXPECT_EQ(cam.poll_fd(), dev.device_fd);
    EXPECT_EQ(dev.queued.size(), 3u);
}

TEST(V4l2Camera, CloseStopsStreamingUnmapsEveryBufferAndClosesTheDevice) {
    FakeV4l2 dev;
    V4l2Camera cam(dev, config_for(dev, PixelFormat::kGrey));
    std::string error;
    ASSERT_TRUE(cam.open(error)) << error;
    const std::size_t mark = dev.log.size();
    cam.close();
    EXPECT_EQ(tail(dev.log, mark),
              (std::vector<std::string>{"STREAMOFF", "munmap", "munmap", "munmap", "close"}));
    EXPECT_EQ(dev.mapped_count, 0);
    EXPECT_FALSE(dev.streaming);
    EXPECT_FALSE(cam.connected());
}

TEST(V4l2Camera, OpeningAgainReleasesThePreviousStreamFirst) {
    FakeV4l2 dev;
    V4l2Camera cam(dev, config_for(dev, PixelFormat::kGrey));
    std::string error;
    ASSERT_TRUE(cam.open(error)) << error;
    ASSERT_TRUE(cam.open(error)) << error;
    EXPECT_EQ(dev.mapped_count, 3);
    EXPECT_EQ(dev.open_fds.size(), 2u);  // the device once, the timer once
    EXPECT_EQ(dev.count("timerfd_create"), 1u);
}

TEST(V4l2Camera, EachFrameIsDequeuedCopiedWithoutRowPaddingAndRequeued) {
    FakeV4l2 dev;
    dev.line_padding = 3;
    V4l2Camera cam(dev, config_for(dev, PixelFormat::kGrey));
    std::string error;
    ASSERT_TRUE(cam.open(error)) << error;
    GreyFrame frame;
    frame.allocate(cam.width(), cam.height());
    // Ten frames through three buffers: only works if every buffer comes back.
    for (std::uint32_t seq = 0; seq < 10; ++seq) {
        ASSERT_TRUE(dev.deliver(grey_payload(8, 4, 3, static_cast<int>(seq)), seq)) << seq;
        const std::size_t mark = dev.log.size();
        ASSERT_EQ(cam.read(frame), ReadResult::kFrame) << cam.last_error();
        EXPECT_EQ(tail(dev.log, mark), (std::vector<std::string>{"DQBUF", "QBUF"}));
        EXPECT_EQ(frame.pixels, grey_payload(8, 4, 0, static_cast<int>(seq)));
        EXPECT_EQ(frame.sequence, seq);
        EXPECT_DOUBLE_EQ(frame.t, 100.25 + seq);
    }
    EXPECT_EQ(dev.queued.size(), 3u);
    EXPECT_EQ(cam.stats().frames, 10u);
    EXPECT_EQ(cam.stats().dropped, 0u);
}

TEST(V4l2Camera, NothingReadyIsNoneWithoutRequeueing) {
    FakeV4l2 dev;
    V4l2Camera cam(dev, config_for(dev, PixelFormat::kGrey));
    std::string error;
    ASSERT_TRUE(cam.open(error)) << error;
    GreyFrame frame;
    frame.allocate(cam.width(), cam.height());
    const std::size_t mark = dev.log.size();
    EXPECT_EQ(cam.read(frame), ReadResult::kNone);
    EXPECT_EQ(tail(dev.log, mark), (std::vector<std::string>{"DQBUF"}));
}

TEST(V4l2Camera, ReadWithinPollsWithTheTimeoutFirst) {
    FakeV4l2 dev;
    V4l2Camera cam(dev, config_for(dev, PixelFormat::kGrey));
    std::string error;
    ASSERT_TRUE(cam.open(error)) << error;
    GreyFrame frame;
    frame.allocate(cam.width(), cam.height());
    std::size_t mark = dev.log.size();
    EXPECT_EQ(cam.read_within(frame, 250), ReadResult::kNone);
    EXPECT_EQ(tail(dev.log, mark), (std::vector<std::string>{"poll 250"}));  // no DQBUF on a timeout
    dev.deliver(grey_payload(8, 4, 0, 1), 0);
    mark = dev.log.size();
    EXPECT_EQ(cam.read_within(frame, 250), ReadResult::kFrame);
    EXPECT_EQ(tail(dev.log, mark), (std::vector<std::string>{"poll 250", "DQBUF", "QBUF"}));
}

TEST(V4l2Camera, YuyvKeepsTheLumaBytes) {
    FakeV4l2 dev;
    V4l2Camera cam(dev, config_for(dev, PixelFormat::kYuyv, 4, 2));
    std::string error;
    ASSERT_TRUE(cam.open(error)) << error;
    GreyFrame frame;
    frame.allocate(cam.width(), cam.height());
    // Y0 U Y1 V per pixel pair; chroma bytes 0x80 must not leak into the grey image.
    dev.deliver({10, 0x80, 20, 0x80, 30, 0x80, 40, 0x80, 50, 0x80, 60, 0x80, 70, 0x80, 80, 0x80}, 0);
    ASSERT_EQ(cam.read(frame), ReadResult::kFrame);
    EXPECT_EQ(frame.pixels, (std::vector<std::uint8_t>{10, 20, 30, 40, 50, 60, 70, 80}));
}

#ifdef RATSLAM_HAVE_TURBOJPEG
std::vector<std::uint8_t> encode_jpeg(const std::vector<std::uint8_t>& grey, int w, int h) {
    tjhandle tj = tjInitCompress();
    unsigned char* jpeg = nullptr;
    unsigned long size = 0;
    const int r = tjCompress2(tj, grey.data(), w, w, h, TJPF_GRAY, &jpeg, &size, TJSAMP_GRAY, 95, 0);
    std::vector<std::uint8_t> out;
    if (r == 0) out.assign(jpeg, jpeg + size);
    tjFree(jpeg);
    tjDestroy(tj);
    return out;
}

TEST(V4l2Camera, MjpegIsDecodedToGreyIntoTheFrame) {
    FakeV4l2 dev;
    V4l2Camera cam(dev, config_for(dev, PixelFormat::kMjpeg, 16, 16));
    std::string error;
    ASSERT_TRUE(cam.open(error)) << error;
    GreyFrame frame;
    frame.allocate(cam.width(), cam.height());
    std::vector<std::uint8_t> grey(256);
    for (std::size_t i = 0; i < grey.size(); ++i) grey[i] = static_cast<std::uint8_t>(i % 16 * 12 + i / 16 * 3);
    const std::vector<std::uint8_t> jpeg = encode_jpeg(grey, 16, 16);
    ASSERT_FALSE(jpeg.empty());
    dev.deliver(jpeg, 0);
    ASSERT_EQ(cam.read(frame), ReadResult::kFrame);
    for (std::size_t i = 0; i < grey.size(); ++i)
        EXPECT_NEAR(frame.pixels[i], grey[i], 6) << i;  // lossy, at quality 95
}

TEST(V4l2Camera, AnUndecodableOrWronglySizedJpegIsCorruptAndItsBufferRequeued) {
    FakeV4l2 dev;
    V4l2Camera cam(dev, config_for(dev, PixelFormat::kMjpeg, 16, 16));
    std::string error;
    ASSERT_TRUE(cam.open(error)) << error;
    GreyFrame frame;
    frame.allocate(cam.width(), cam.height());
    dev.deliver({0xFF, 0xD8, 0x00, 0x01, 0x02}, 0);
    EXPECT_EQ(cam.read(frame), ReadResult::kNone);
    dev.deliver(encode_jpeg(std::vector<std::uint8_t>(64, 7), 8, 8), 1);
    EXPECT_EQ(cam.read(frame), ReadResult::kNone);
    EXPECT_EQ(cam.stats().corrupt, 2u);
    EXPECT_EQ(dev.queued.size(), 3u);
}
#endif

TEST(V4l2Camera, GapsInTheSequenceNumbersCountAsDroppedFrames) {
    FakeV4l2 dev;
    V4l2Camera cam(dev, config_for(dev, PixelFormat::kGrey));
    std::string error;
    ASSERT_TRUE(cam.open(error)) << error;
    GreyFrame frame;
    frame.allocate(cam.width(), cam.height());
    for (std::uint32_t seq : {5u, 6u, 9u, 10u, 14u}) {
        dev.deliver(grey_payload(8, 4, 0, 0), seq);
        ASSERT_EQ(cam.read(frame), ReadResult::kFrame);
    }
    EXPECT_EQ(cam.stats().dropped, 2u + 3u);  // 7, 8 and 11, 12, 13; none before the first
}

TEST(V4l2Camera, TheSequenceCounterWrappingIsNotADrop) {
    FakeV4l2 dev;
    V4l2Camera cam(dev, config_for(dev, PixelFormat::kGrey));
    std::string error;
    ASSERT_TRUE(cam.open(error)) << error;
    GreyFrame frame;
    frame.allocate(cam.width(), cam.height());
    for (std::uint32_t seq : {0xFFFFFFFEu, 0xFFFFFFFFu, 0u, 2u}) {
        dev.deliver(grey_payload(8, 4, 0, 0), seq);
        ASSERT_EQ(cam.read(frame), ReadResult::kFrame);
    }
    EXPECT_EQ(cam.stats().dropped, 1u);
}

TEST(V4l2Camera, ABufferFlaggedAsErroneousIsSkippedAndRequeued) {
    FakeV4l2 dev;
    V4l2Camera cam(dev, config_for(dev, PixelFormat::kGrey));
    std::string error;
    ASSERT_TRUE(cam.open(error)) << error;
    GreyFrame frame;
    frame.allocate(cam.width(), cam.height());
    dev.deliver(grey_payload(8, 4, 0, 0), 0, /*error_flag=*/true);
    EXPECT_EQ(cam.read(frame), ReadResult::kNone);
    EXPECT_EQ(cam.stats().corrupt, 1u);
    EXPECT_EQ(cam.stats().frames, 0u);
    EXPECT_EQ(dev.queued.size(), 3u);
}

TEST(V4l2Camera, AShortPayloadIsCorruptNotReadPastItsEnd) {
    FakeV4l2 dev;
    V4l2Camera cam(dev, config_for(dev, PixelFormat::kGrey));
    std::string error;
    ASSERT_TRUE(cam.open(error)) << error;
    GreyFrame frame;
    frame.allocate(cam.width(), cam.height());
    dev.deliver(std::vector<std::uint8_t>(31, 1), 0);  // one byte short of 8x4
    EXPECT_EQ(cam.read(frame), ReadResult::kNone);
    EXPECT_EQ(cam.stats().corrupt, 1u);
}

TEST(V4l2Camera, AFrameOfAnotherSizeThanTheCameraIsRefused) {
    FakeV4l2 dev;
    V4l2Camera cam(dev, config_for(dev, PixelFormat::kGrey));
    std::string error;
    ASSERT_TRUE(cam.open(error)) << error;
    GreyFrame frame;
    frame.allocate(4, 4);
    dev.deliver(grey_payload(8, 4, 0, 0), 0);
    EXPECT_EQ(cam.read(frame), ReadResult::kError);
    EXPECT_EQ(dev.done.size(), 1u);  // not dequeued
}

TEST(V4l2Camera, AFormatTheDeviceLacksIsRefusedNamingDeviceAndFormat) {
    FakeV4l2 dev;
    dev.offered = {V4L2_PIX_FMT_YUYV};
    V4l2Camera cam(dev, config_for(dev, PixelFormat::kGrey));
    std::string error;
    EXPECT_FALSE(cam.open(error));
    EXPECT_NE(error.find(dev.path), std::string::npos) << error;
    EXPECT_NE(error.find("GREY"), std::string::npos) << error;
    EXPECT_EQ(dev.open_fds.size(), 1u);  // only the timer is left open
}

TEST(V4l2Camera, AMissingDeviceIsRefusedNamingIt) {
    FakeV4l2 dev;
    dev.present = false;
    V4l2Camera cam(dev, config_for(dev, PixelFormat::kGrey));
    std::string error;
    EXPECT_FALSE(cam.open(error));
    EXPECT_EQ(error, dev.path + ": open: " + std::strerror(ENOENT));
}

TEST(V4l2Camera, AnUnplugReleasesEverythingAndPollsTheRetryTimerInstead) {
    FakeV4l2 dev;
    V4l2Camera cam(dev, config_for(dev, PixelFormat::kGrey));
    std::string error;
    ASSERT_TRUE(cam.open(error)) << error;
    GreyFrame frame;
    frame.allocate(cam.width(), cam.height());
    dev.unplug();
    EXPECT_EQ(cam.read(frame), ReadResult::kDisconnected);
    EXPECT_FALSE(cam.connected());
    EXPECT_EQ(cam.poll_fd(), dev.timer_fd);
    EXPECT_EQ(dev.mapped_count, 0);
    EXPECT_EQ(dev.open_fds.size(), 1u);  // the device's descriptor is closed, the timer stays
    EXPECT_EQ(dev.armed_ns, (std::vector<std::int64_t>{100000000}));
    EXPECT_EQ(cam.stats().disconnects, 1u);
    // Before the timer fires nothing is tried.
    const std::size_t opens = dev.count("open " + dev.path);
    EXPECT_EQ(cam.read(frame), ReadResult::kNone);
    EXPECT_EQ(dev.count("open " + dev.path), opens);
}

TEST(V4l2Camera, ReopeningBacksOffExponentiallyUpToTheLimit) {
    FakeV4l2 dev;
    V4l2Config c = config_for(dev, PixelFormat::kGrey);
    c.reconnect_max_ms = 300;
    V4l2Camera cam(dev, c);
    std::string error;
    ASSERT_TRUE(cam.open(error)) << error;
    GreyFrame frame;
    frame.allocate(cam.width(), cam.height());
    dev.unplug();
    EXPECT_EQ(cam.read(frame), ReadResult::kDisconnected);
    for (int attempt = 0; attempt < 3; ++attempt) {
        dev.fire_timer();
        EXPECT_EQ(cam.read(frame), ReadResult::kDisconnected);
    }
    EXPECT_EQ(dev.armed_ns, (std::vector<std::int64_t>{100000000, 200000000, 300000000, 300000000}));
    EXPECT_EQ(cam.stats().failed_reopens, 3u);
    EXPECT_NE(cam.last_error().find("open"), std::string::npos) << cam.last_error();
}

TEST(V4l2Camera, AfterAReplugTheSamePathIsReopenedAndFramesFlowAgain) {
    FakeV4l2 dev;
    V4l2Camera cam(dev, config_for(dev, PixelFormat::kGrey));
    std::string error;
    ASSERT_TRUE(cam.open(error)) << error;
    GreyFrame frame;
    frame.allocate(cam.width(), cam.height());
    dev.deliver(grey_payload(8, 4, 0, 0), 41);
    ASSERT_EQ(cam.read(frame), ReadResult::kFrame);
    dev.unplug();
    ASSERT_EQ(cam.read(frame), ReadResult::kDisconnected);
    dev.replug();
    dev.fire_timer();
    const std::size_t mark = dev.log.size();
    EXPECT_EQ(cam.read(frame), ReadResult::kNone);
    EXPECT_EQ(tail(dev.log, mark)[1], "open " + dev.path);
    EXPECT_TRUE(cam.connected());
    EXPECT_EQ(cam.poll_fd(), dev.device_fd);
    EXPECT_EQ(cam.stats().reconnects, 1u);
    EXPECT_EQ(cam.stats().next_retry_ms, 0);
    // The new stream counts from 0 again: that is not 4294967254 dropped frames.
    dev.deliver(grey_payload(8, 4, 0, 5), 0);
    ASSERT_EQ(cam.read(frame), ReadResult::kFrame);
    EXPECT_EQ(frame.pixels, grey_payload(8, 4, 0, 5));
    EXPECT_EQ(cam.stats().dropped, 0u);
    // And a second unplug starts the back-off from the bottom again.
    dev.unplug();
    ASSERT_EQ(cam.read(frame), ReadResult::kDisconnected);
    EXPECT_EQ(dev.armed_ns.back(), 100000000);
}

TEST(V4l2Camera, PixelFormatNamesRoundTrip) {
    for (PixelFormat f : {PixelFormat::kGrey, PixelFormat::kYuyv, PixelFormat::kMjpeg}) {
        PixelFormat parsed{};
        ASSERT_TRUE(parse_pixel_format(pixel_format_name(f), parsed));
        EXPECT_EQ(parsed, f);
    }
    PixelFormat parsed{};
    EXPECT_FALSE(parse_pixel_format("RGB3", parsed));
}

// Real hardware: runs only where a camera is plugged in (RATSLAM_TEST_CAMERA or /dev/video0).
TEST(V4l2CameraHardware, CapturesAFrameFromARealCamera) {
    const char* env = std::getenv("RATSLAM_TEST_CAMERA");
    const std::string path = env ? env : "/dev/video0";
    if (::access(path.c_str(), R_OK | W_OK) != 0) GTEST_SKIP() << "no camera at " << path;
    V4l2Config c;
    c.device = path;
    c.width = 320;
    c.height = 240;
    c.format = PixelFormat::kYuyv;
    V4l2Camera cam(real_sys(), c);
    std::string error;
    if (!cam.open(error)) GTEST_SKIP() << "camera present but not usable for YUYV capture: " << error;
    GreyFrame frame;
    frame.allocate(cam.width(), cam.height());
    ReadResult r = ReadResult::kNone;
    for (int i = 0; i < 20 && r == ReadResult::kNone; ++i) r = cam.read_within(frame, 200);
    EXPECT_EQ(r, ReadResult::kFrame) << cam.last_error();
}

}  // namespace
}  // namespace ratslam::drivers
