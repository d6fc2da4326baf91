#include <gtest/gtest.h>

#include <cmath>

#include "ratslam/visual_odometry.hpp"
#include "test_helpers.hpp"

namespace ratslam {
namespace {

using testing::Image;
using testing::random_image;
using testing::shift_columns;

constexpr double kPi = 3.14159265358979323846;

VisualOdometryParams vo_params() {
    VisualOdometryParams p;
    p.camera_fov_deg = 60.0;
    p.camera_hz = 10.0;
    p.vtrans_scaling = 100.0;
    p.vtrans_max = 20.0;
    return p;
}

TEST(VisualOdometry, FirstFrameReportsNoMotion) {
    VisualOdometry vo(vo_params(), 120, 20);
    const Image a = random_image(120, 20, 1);
    const Odometry o = vo.process(a.view(), 0.1);
    EXPECT_EQ(o.vtrans, 0.0);
    EXPECT_EQ(o.vrot, 0.0);
    EXPECT_TRUE(vo.primed());
}

TEST(VisualOdometry, ScenePanningGivesRotationFromTheTimestamps) {
    // The scene moves 6 columns right: the camera turned left by
    // 6 * 60deg/120 = 3 degrees. Over 0.05 s (not the nominal 0.1 s) that is
    // 60 deg/s.
    VisualOdometry vo(vo_params(), 120, 20);
    const Image a = random_image(120, 20, 2);
    vo.process(a.view(), 0.0);
    const Odometry o = vo.process(shift_columns(a, 6).view(), 0.05);
    EXPECT_NEAR(o.vrot, 3.0 * kPi / 180.0 / 0.05, 1e-9);
    const Odometry back = vo.process(a.view(), 0.1);
    EXPECT_NEAR(back.vrot, -3.0 * kPi / 180.0 / 0.1, 1e-9);
}

TEST(VisualOdometry, TranslationFollowsTheProfileDifferenceAndIsCapped) {
    VisualOdometryParams p = vo_params();
    VisualOdometry vo(p, 40, 10);
    Image a{40, 10, std::vector<std::uint8_t>(400, 100)};
    Image b = a;
    for (auto& v : b.pixels) v = 110;  // every column 10/255 brighter
    vo.process(a.view(), 0.0);
    const Odometry o = vo.process(b.view(), 0.1);
    // At the nominal rate vtrans = diff * scaling.
    EXPECT_NEAR(o.vtrans, 10.0 / 255.0 * 100.0, 1e-4);
    // Twice the interval, same image change: half the speed.
    const Odometry o2 = vo.process(a.view(), 0.2);
    EXPECT_NEAR(o2.vtrans, 10.0 / 255.0 * 100.0 / 2.0, 1e-4);
    // Capped at vtrans_max.
    p.vtrans_max = 1.0;
    VisualOdometry capped(p, 40, 10);
    capped.process(a.view(), 0.0);
    EXPECT_NEAR(capped.process(b.view(), 0.1).vtrans, 1.0, 1e-9);
}

TEST(VisualOdometry, RegionsAreHonoured) {
    VisualOdometryParams p = vo_params();
    p.vrot_image_y_min = 0;
    p.vrot_image_y_max = 10;   // top half for rotation
    p.vtrans_image_y_min = 10;
    p.vtrans_image_y_max = 20; // bottom half for translation
    VisualOdometry vo(p, 120, 20);
    Image a = random_image(120, 20, 3);
    Image b = a;
    // Only the bottom half changes brightness; the top half is unchanged.
    for (int y = 10; y < 20; ++y)
        for (int x = 0; x < 120; ++x) b.at(x, y) = static_cast<std::uint8_t>(std::min(255, b.at(x, y) + 20));
    vo.process(a.view(), 0.0);
    const Odometry o = vo.process(b.view(), 0.1);
    EXPECT_EQ(o.vrot, 0.0);
    EXPECT_GT(o.vtrans, 0.0);
}

}  // namespace
}  // namespace ratslam
