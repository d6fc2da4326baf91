// From a configuration's wheels (counts per revolution, wheel radius, track
// width) to the motion the engine gets, with the compass fused in: a straight
// line, a turn in place, a compass that disagrees with the wheels, a heading
// that wraps at +-pi, an encoder counter that wraps at its width.
#include <gtest/gtest.h>

#include <cmath>

#include "ratslam_drivers/can_encoders.hpp"
#include "ratslam_drivers/compass.hpp"
#include "ratslam_drivers/odometry.hpp"

namespace ratslam::drivers {
namespace {

constexpr double kPi = 3.14159265358979323846;

// 1000 counts per turn of a wheel of radius 0.05 m: one count is 0.1 pi mm.
WheelGeometry geometry() {
    WheelGeometry g;
    g.counts_per_revolution = 1000;
    g.wheel_radius_m = 0.05;
    g.track_width_m = 0.2;
    return g;
}
constexpr double kMetresPerCount = 2.0 * kPi * 0.05 / 1000.0;

TEST(WheelGeometry, TicksPerMetreFromCountsAndRadiusReversedEncodersNegative) {
    WheelGeometry g = geometry();
    g.right_reversed = true;
    const DiffDriveParams p = diff_drive_params(g);
    EXPECT_NEAR(p.ticks_per_metre_left, 1.0 / kMetresPerCount, 1e-9);
    EXPECT_NEAR(p.ticks_per_metre_right, -1.0 / kMetresPerCount, 1e-9);
    EXPECT_EQ(p.wheel_base, 0.2);
    EXPECT_TRUE(check(p).empty());
    EXPECT_FALSE(check(diff_drive_params(WheelGeometry{})).empty());
}

TEST(WheelGeometry, AStraightLine) {
    WheelOdometry odo(diff_drive_params(geometry()));
    odo.update(0, 0, 0.0);
    const Motion m = odo.update(500, 500, 0.5);  // half a turn of each wheel in 0.5 s
    EXPECT_NEAR(m.vtrans, 500 * kMetresPerCount / 0.5, 1e-12);
    EXPECT_NEAR(m.vtrans, 0.05 * kPi * 2.0 * 0.5 / 0.5, 1e-12);
    EXPECT_DOUBLE_EQ(m.vrot, 0.0);
}

TEST(WheelGeometry, ATurnInPlaceWithAReversedEncoder) {
    WheelGeometry g = geometry();
    g.right_reversed = true;  // the right encoder counts down as its wheel rolls forwards
    WheelOdometry odo(diff_drive_params(g));
    odo.update(0, 0, 0.0);
    // Left wheel back 100 counts, right wheel forwards 100 (its counter going down).
    const Motion m = odo.update(-100, -100, 0.1);
    EXPECT_NEAR(m.vtrans, 0.0, 1e-12);
    EXPECT_NEAR(m.vrot, 2.0 * 100 * kMetresPerCount / 0.2 / 0.1, 1e-9);  // counter-clockwise
    EXPECT_GT(m.vrot, 0.0);
}

TEST(WheelGeometry, ACompassThatDisagreesPullsTheRotationTowardsItselfByTheDocumentedRule) {
    const double gain = 0.5, dt = 0.1;
    HeadingFusion fusion(gain);
    fusion.update(0.0, 0.0, dt);  // the first reading sets the heading
    // The wheels say 1 rad/s; the compass says the robot has not turned.
    const double vrot = fusion.update(1.0, 0.0, dt);
    const double alpha = 1.0 - std::exp(-gain * dt);
    EXPECT_NEAR(vrot, 1.0 + alpha * (0.0 - 1.0 * dt) / dt, 1e-12);
    EXPECT_LT(vrot, 1.0);
    EXPECT_GT(vrot, 0.0);
    // Gain 0: the wheels alone, whatever the compass says.
    HeadingFusion off(0.0);
    off.update(0.0, 0.0, dt);
    EXPECT_DOUBLE_EQ(off.update(1.0, 2.0, dt), 1.0);
    // A wheel slip the compass does not see is taken back: 20 s later the
    // fused heading is the compass's to within exp(-gain 20 s).
    HeadingFusion slip(gain);
    slip.update(0.0, 0.0, dt);
    slip.update(5.0, 0.0, dt);  // 0.5 rad of slip in one interval
    for (int i = 0; i < 200; ++i) slip.update(0.0, 0.0, dt);
    EXPECT_NEAR(slip.heading(), 0.0, 0.5 * std::exp(-gain * 20.0) * 1.01);
}

TEST(WheelGeometry, AHeadingWrappingAtPiIsAStepNotATurn) {
    HeadingFusion fusion(0.5);
    const double dt = 0.1, rate = 0.8;  // turning counter-clockwise across +-pi
    double compass = kPi - 0.1;
    fusion.update(rate, compass, dt);
    for (int i = 0; i < 5; ++i) {
        compass = wrap_angle(compass + rate * dt);
        const double vrot = fusion.update(rate, compass, dt);  // wheels and compass agree
        EXPECT_NEAR(vrot, rate, 1e-9) << i;
    }
    EXPECT_LT(compass, 0.0);  // it did cross
    EXPECT_NEAR(fusion.heading(), compass, 1e-9);
}

TEST(WheelGeometry, AnEncoderCounterWrappingAtItsWidthIsAStepNotAJump) {
    CanCounterField field;
    field.width = 2;  // a 16-bit running counter
    WheelCount left(field), right(field);
    WheelOdometry odo(diff_drive_params(geometry()));
    left.report(65530);
    right.report(65530);
    odo.update(left.total(), right.total(), 0.0);
    left.report(4);  // 65530 -> 65535 -> 0 -> 4: +10 counts
    right.report(4);
    const Motion m = odo.update(left.total(), right.total(), 0.1);
    EXPECT_NEAR(m.vtrans, 10 * kMetresPerCount / 0.1, 1e-12);
    EXPECT_DOUBLE_EQ(m.vrot, 0.0);
    left.report(65534);  // and back: 4 -> 65534 is -6 counts
    right.report(65534);
    EXPECT_NEAR(odo.update(left.total(), right.total(), 0.2).vtrans, -6 * kMetresPerCount / 0.1, 1e-12);
}

}  // namespace
}  // namespace ratslam::drivers
