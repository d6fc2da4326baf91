// The quadrature state machine, the encoder odometry fed by scripted edge
// events, and differential-drive odometry.
#include <gtest/gtest.h>

#include <cmath>
#include <deque>

#include "ratslam_drivers/encoders.hpp"
#include "ratslam_drivers/odometry.hpp"
#include "ratslam_drivers/quadrature.hpp"
#ifdef RATSLAM_HAVE_GPIOD
#include "ratslam_drivers/gpiod_edge_source.hpp"
#endif

namespace ratslam::drivers {
namespace {

// Forward is A leading B: 00 -> 10 -> 11 -> 01 -> 00.
constexpr bool kForward[4][2] = {{true, false}, {true, true}, {false, true}, {false, false}};

TEST(Quadrature, AFullForwardCycleCountsFourAndBackwardsUndoesIt) {
    QuadratureDecoder d;
    for (const auto& s : kForward) EXPECT_EQ(d.update(s[0], s[1]), +1);
    EXPECT_EQ(d.counts().count, 4);
    for (int i = 2; i >= 0; --i) EXPECT_EQ(d.update(kForward[i][0], kForward[i][1]), -1);
    EXPECT_EQ(d.update(false, false), -1);
    EXPECT_EQ(d.counts().count, 0);
    EXPECT_EQ(d.counts().invalid, 0u);
}

TEST(Quadrature, BothChannelsChangingAtOnceIsInvalidAndNotCounted) {
    QuadratureDecoder d;
    EXPECT_EQ(d.update(true, true), 0);    // 00 -> 11
    EXPECT_EQ(d.update(false, true), +1);  // 11 -> 01: decoding goes on from the new state
    EXPECT_EQ(d.update(true, false), 0);   // 01 -> 10
    EXPECT_EQ(d.counts().invalid, 2u);
    EXPECT_EQ(d.counts().count, 1);
}

TEST(Quadrature, TheSameStateAgainIsNoStep) {
    QuadratureDecoder d(true, false);
    EXPECT_EQ(d.update(true, false), 0);
    EXPECT_EQ(d.counts().count, 0);
    EXPECT_EQ(d.counts().invalid, 0u);
}

TEST(Quadrature, EdgesStepFromTheInitialLevels) {
    QuadratureDecoder d(true, true);  // starts at 11
    EXPECT_EQ(d.edge(0, false), +1);  // A falls: 11 -> 01 forward
    EXPECT_EQ(d.edge(1, false), +1);  // B falls: 01 -> 00
    EXPECT_EQ(d.edge(0, true), +1);   // A rises: 00 -> 10
    EXPECT_EQ(d.edge(0, false), -1);  // A falls back: 10 -> 00
    EXPECT_EQ(d.counts().count, 2);
}

TEST(Quadrature, AnEdgeToTheLevelAlreadyHeldIsAMissedEdge) {
    QuadratureDecoder d;
    EXPECT_EQ(d.edge(0, true), +1);
    EXPECT_EQ(d.edge(0, true), 0);  // the fall between the two rises was lost
    EXPECT_EQ(d.counts().missed, 1u);
    EXPECT_EQ(d.counts().count, 1);
    EXPECT_TRUE(d.a());
}

// A scripted EdgeEventSource.
class ScriptedEdges final : public EdgeEventSource {
public:
    std::deque<EdgeEvent> pending;
    bool levels[kEncoderLines] = {};
    int reads = 0;
    std::string error;

    int poll_fd() const override { return 42; }
    int read_events(EdgeEvent* out, int max) override {
        ++reads;
        int n = 0;
        while (n < max && !pending.empty()) {
            out[n++] = pending.front();
            pending.pop_front();
        }
        return n;
    }
    bool initial_level(EncoderLine line) const override { return levels[line]; }
    const std::string& last_error() const override { return error; }

    // Quarter-steps of one wheel (A leading B is forward) as edge events.
    void turn(EncoderLine a, int steps) {
        for (int i = 0; i < std::abs(steps); ++i) {
            // Which channel changes next: forward alternates A, B, A, B from 00.
            const int phase = steps > 0 ? (position(a) % 4 + 4) % 4 : ((position(a) - 1) % 4 + 4) % 4;
            const bool on_a = phase % 2 == 0;
            const auto line = static_cast<std::uint8_t>(on_a ? a : a + 1);
            levels[line] = !levels[line];
            pending.push_back({t_++, line, levels[line]});
            pos_[a / 2] += steps > 0 ? 1 : -1;
        }
    }

private:
    int position(EncoderLine a) const { return pos_[a / 2]; }
    int pos_[2] = {0, 0};
    std::int64_t t_ = 0;
};

DiffDriveParams robot() { return {1000.0, 1000.0, 0.25}; }

TEST(EncoderOdometry, CountsBothWheelsFromInterleavedEvents) {
    ScriptedEdges edges;
    EncoderOdometry odo(edges, robot());
    edges.turn(kLeftA, 10);
    edges.turn(kRightA, -6);
    edges.turn(kLeftA, -3);
    ASSERT_TRUE(odo.drain());
    EXPECT_EQ(odo.left().count, 7);
    EXPECT_EQ(odo.right().count, -6);
    EXPECT_EQ(odo.left().invalid + odo.left().missed + odo.right().missed, 0u);
}

TEST(EncoderOdometry, MissedEdgesAreCountedAndTheirStepsNotGuessed) {
    ScriptedEdges edges;
    EncoderOdometry odo(edges, robot());
    edges.pending = {{0, kLeftA, true}, {1, kLeftB, true}, {2, kLeftB, true}};  // B's fall lost
    ASSERT_TRUE(odo.drain());
    EXPECT_EQ(odo.left().count, 2);
    EXPECT_EQ(odo.left().missed, 1u);
}

TEST(EncoderOdometry, ADrainReadsABoundedNumberOfBatches) {
    ScriptedEdges edges;
    EncoderOdometry odo(edges, robot());
    edges.turn(kLeftA, EncoderOdometry::kBatch * EncoderOdometry::kMaxBatches + 10);
    ASSERT_TRUE(odo.drain());
    EXPECT_EQ(edges.reads, EncoderOdometry::kMaxBatches);
    EXPECT_EQ(edges.pending.size(), 10u);  // left for the next turn of the loop
    ASSERT_TRUE(odo.drain());
    EXPECT_EQ(odo.left().count, EncoderOdometry::kBatch * EncoderOdometry::kMaxBatches + 10);
}

TEST(EncoderOdometry, StartsFromTheLinesInitialLevels) {
    ScriptedEdges edges;
    edges.levels[kLeftA] = edges.levels[kLeftB] = true;  // at 11
    EncoderOdometry odo(edges, robot());
    edges.pending = {{0, kLeftA, false}};  // 11 -> 01: forward
    ASSERT_TRUE(odo.drain());
    EXPECT_EQ(odo.left().count, 1);
    EXPECT_EQ(odo.left().missed, 0u);
}

TEST(EncoderOdometry, MotionIsTheMeanSpeedOverEachInterval) {
    ScriptedEdges edges;
    EncoderOdometry odo(edges, robot());
    EXPECT_EQ(odo.motion_until(1.0).vtrans, 0.0);  // reference only
    edges.turn(kLeftA, 100);
    edges.turn(kRightA, 100);
    ASSERT_TRUE(odo.drain());
    const Motion m = odo.motion_until(1.5);
    EXPECT_DOUBLE_EQ(m.vtrans, 0.1 / 0.5);
    EXPECT_DOUBLE_EQ(m.vrot, 0.0);
}

TEST(DiffDrive, TheRightWheelFasterTurnsLeft) {
    const Motion m = diff_drive_motion(robot(), 0, 250, 0.5);  // right wheel 0.25 m in 0.5 s
    EXPECT_DOUBLE_EQ(m.vtrans, 0.125 / 0.5);
    EXPECT_DOUBLE_EQ(m.vrot, 0.25 / 0.25 / 0.5);
}

TEST(DiffDrive, SpinningOnTheSpotHasNoTranslation) {
    const Motion m = diff_drive_motion(robot(), -100, 100, 1.0);
    EXPECT_DOUBLE_EQ(m.vtrans, 0.0);
    EXPECT_DOUBLE_EQ(m.vrot, 0.2 / 0.25);
}

TEST(DiffDrive, AReversedEncoderIsANegativeScale) {
    DiffDriveParams p = robot();
    p.ticks_per_metre_left = -1000.0;
    EXPECT_DOUBLE_EQ(diff_drive_motion(p, -100, 100, 1.0).vtrans, 0.1);
}

TEST(DiffDrive, NoTimeNoMotion) {
    EXPECT_EQ(diff_drive_motion(robot(), 100, 100, 0.0).vtrans, 0.0);
}

TEST(DiffDrive, UnusableParametersAreNamed) {
    EXPECT_EQ(check(robot()), "");
    DiffDriveParams p = robot();
    p.wheel_base = 0.0;
    EXPECT_NE(check(p).find("wheel_base"), std::string::npos);
    p = robot();
    p.ticks_per_metre_right = 0.0;
    EXPECT_NE(check(p).find("ticks_per_metre_right"), std::string::npos);
}

#ifdef RATSLAM_HAVE_GPIOD
TEST(GpiodEdgeSource, AMissingChipIsRefusedNamingIt) {
    GpiodEdgeSource source;
    GpioEncoderConfig config;
    config.chip = "gpiochip-that-does-not-exist";
    std::string error;
    EXPECT_FALSE(source.open(config, error));
    EXPECT_EQ(error.rfind(config.chip + ": cannot open the GPIO chip", 0), 0u) << error;
    EXPECT_EQ(source.poll_fd(), -1);
}

// Real hardware: set RATSLAM_TEST_GPIOCHIP (e.g. a gpio-sim chip) to run it.
TEST(GpiodEdgeSourceHardware, RequestsTheFourLines) {
    const char* chip = std::getenv("RATSLAM_TEST_GPIOCHIP");
    if (!chip) GTEST_SKIP() << "RATSLAM_TEST_GPIOCHIP not set: no GPIO chip to test on";
    GpiodEdgeSource source;
    GpioEncoderConfig config;
    config.chip = chip;
    config.offsets = {0, 1, 2, 3};
    std::string error;
    ASSERT_TRUE(source.open(config, error)) << error;
    EdgeEvent events[8];
    EXPECT_GE(source.read_events(events, 8), 0);
}
#endif

}  // namespace
}  // namespace ratslam::drivers
