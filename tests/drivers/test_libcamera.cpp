// The libcamera backend (built with -DRATSLAM_LIBCAMERA=ON). Without a camera
// only its refusal is checked; with one (a Pi camera) a frame is captured.
#include <gtest/gtest.h>
#include <poll.h>

#include "ratslam_drivers/libcamera_camera.hpp"

namespace ratslam::drivers {
namespace {

TEST(LibcameraCamera, AnUnknownCameraIdIsRefusedNamingIt) {
    LibcameraCamera cam(real_sys());
    LibcameraConfig c;
    c.camera_id = "/no/such/camera";
    std::string error;
    EXPECT_FALSE(cam.open(c, error));
    EXPECT_NE(error.find("/no/such/camera"), std::string::npos) << error;
    EXPECT_EQ(cam.poll_fd(), -1);  // everything released
}

TEST(LibcameraCameraHardware, CapturesAFrame) {
    LibcameraCamera cam(real_sys());
    LibcameraConfig c;
    c.width = 320;
    c.height = 240;
    std::string error;
    if (!cam.open(c, error)) GTEST_SKIP() << error;
    GreyFrame frame;
    frame.allocate(cam.width(), cam.height());
    ReadResult r = ReadResult::kNone;
    for (int i = 0; i < 50 && r == ReadResult::kNone; ++i) {
        pollfd p{cam.poll_fd(), POLLIN, 0};
        ::poll(&p, 1, 100);
        r = cam.read(frame);
    }
    EXPECT_EQ(r, ReadResult::kFrame) << cam.last_error();
}

}  // namespace
}  // namespace ratslam::drivers
