// The daemon's per-frame path (FrameLoop, what ratslamd's event loop calls at
// each frame) fed by the robot's odometry as the configuration opens it:
// CAN counters fused with a compass, GPIO quadrature edges; and a recording's
// own odometry on the host.
#include <gtest/gtest.h>

#include <cmath>
#include <string>
#include <vector>

#include "daemon_config.hpp"
#include "daemon_harness.hpp"
#include "fake_robot.hpp"
#include "frame_loop.hpp"
#include "ratslam_drivers/playback.hpp"

namespace ratslam::daemon {
namespace {

using daemon_test::FakeEdges;
using daemon_test::FakeRobotSys;
using daemon_test::ScriptedFrames;
using daemon_test::TempDir;

constexpr double kPi = 3.14159265358979323846;
// The wheels below: 1000 counts per turn, radius 0.05 m, track 0.2 m.
constexpr double kMetresPerCount = 2.0 * kPi * 0.05 / 1000.0;
constexpr double kTrack = 0.2, kDt = 0.1;

const char* const kEngine = "[ratslam]\ntemplate_x_size = 32\ntemplate_y_size = 12\nvt_shift_match = 4\npc_dim_xy = 30\n";

DaemonConfig load(const std::string& tables) {
    TempDir dir;
    const auto file = dir / "ratslamd.toml";
    daemon_test::write_text(file, "[daemon]\nstate_directory = \"/s\"\nsource = \"camera\"\n" + tables + kEngine);
    DaemonConfig c;
    std::string error;
    EXPECT_TRUE(load_daemon_config(file.string(), c, error)) << error;
    return c;
}

std::string can_encoders() {
    return "[encoders]\nbackend = \"can\"\ncounts_per_revolution = 1000\nwheel_radius_m = 0.05\ntrack_width_m = 0.2\n"
           "can_interface = \"can0\"\ncan_left_id = 0x201\ncan_right_id = 0x201\ncan_right_offset = 4\n"
           "can_width = 4\ncan_signed = true\n";
}

TEST(FrameLoop, ACameraMapsWithTheCanEncodersFusedWithTheCompass) {
    const DaemonConfig c = load(can_encoders() + "[compass]\nchip = \"qmc5883l\"\nfusion_gain_per_s = 0.5\n");
    FakeRobotSys sys;
    RobotOdometry odometry;
    std::string key, error;
    ASSERT_TRUE(odometry.open(c.encoders, c.compass, sys, key, error)) << key << ": " << error;
    ASSERT_NE(odometry.source(), nullptr);
    ScriptedFrames camera(60);
    drivers::GreyFrame frame;
    frame.allocate(camera.width(), camera.height());
    Engine engine(c.engine.params, c.robot_id, camera.width(), camera.height());
    FrameLoop loop(camera, odometry.source(), frame, engine);

    const double straight = 50 * kMetresPerCount / kDt;           // both wheels +50 counts a frame
    const double turn = 2.0 * 50 * kMetresPerCount / kTrack / kDt;  // left -50, right +50
    std::int32_t left = 1000000, right = -5;  // the controller's counters start anywhere
    double heading = 0.3;
    for (int i = 0; i < 60; ++i) {
        const bool turning = i > 20;
        if (i > 0) {
            left += turning ? -50 : 50;
            right += 50;
            // The compass follows the true heading until frame 50, then sticks.
            if (turning && i <= 50) heading += turn * kDt;
        }
        sys.report_counts(left, right);
        sys.set_heading(std::remainder(heading, 2.0 * kPi));
        ASSERT_EQ(loop.step(), StepResult::kProcessed) << i;
        const Odometry& o = loop.last().odometry;  // what drove the frame
        if (i == 0) {
            EXPECT_EQ(o.vtrans, 0.0);  // the first counts are the reference
            EXPECT_EQ(o.vrot, 0.0);
        } else if (!turning) {
            EXPECT_NEAR(o.vtrans, straight, 1e-9) << i;
            EXPECT_NEAR(o.vrot, 0.0, 2e-3) << i;
        } else if (i <= 50) {
            EXPECT_NEAR(o.vtrans, 0.0, 1e-9) << i;
            EXPECT_NEAR(o.vrot, turn, 2e-3) << i;  // the compass agrees with the wheels
        } else {
            // The compass says the robot stopped turning: the fused rotation is pulled below the wheels'.
            EXPECT_LT(o.vrot, turn - 0.05 * (i - 50)) << i;
            EXPECT_GT(o.vrot, 0.0) << i;
        }
    }
    EXPECT_EQ(odometry.compass_stats()->reads, 60u);
    EXPECT_EQ(odometry.compass_stats()->failures, 0u);
    EXPECT_EQ(sys.compass_reads, 60u);
    EXPECT_FALSE(loop.odometry_failed());
    EXPECT_EQ(loop.step(), StepResult::kEnd);
    EXPECT_EQ(engine.robot().counters().frames, 60u);
}

TEST(FrameLoop, ACameraMapsWithGpioQuadratureEncoders) {
    const DaemonConfig c = load(
        "[encoders]\nbackend = \"gpiod\"\ncounts_per_revolution = 1000\nwheel_radius_m = 0.05\ntrack_width_m = 0.2\n"
        "right_reversed = true\n");
    FakeRobotSys sys;
    FakeEdges edges;
    RobotOdometry odometry;
    std::string key, error;
    ASSERT_TRUE(odometry.open(c.encoders, c.compass, sys, key, error, &edges)) << key << ": " << error;
    EXPECT_EQ(odometry.compass_stats(), nullptr);
    ScriptedFrames camera(30);
    drivers::GreyFrame frame;
    frame.allocate(camera.width(), camera.height());
    Engine engine(c.engine.params, c.robot_id, camera.width(), camera.height());
    FrameLoop loop(camera, odometry.source(), frame, engine);
    ASSERT_EQ(loop.step(), StepResult::kProcessed);
    for (int i = 1; i < 30; ++i) {
        edges.turn(false, 40);   // left forwards
        edges.turn(true, -30);   // right forwards too: its encoder is reversed
        ASSERT_EQ(loop.step(), StepResult::kProcessed);
        const Odometry& o = loop.last().odometry;
        EXPECT_NEAR(o.vtrans, 35 * kMetresPerCount / kDt, 1e-9) << i;
        EXPECT_NEAR(o.vrot, -10 * kMetresPerCount / kTrack / kDt, 1e-9) << i;  // left faster: clockwise
    }
}

TEST(FrameLoop, WithoutEncodersACameraUsesVisualOdometry) {
    const DaemonConfig c = load("");
    ASSERT_TRUE(c.visual_odometry);
    FakeRobotSys sys;
    RobotOdometry odometry;
    std::string key, error;
    ASSERT_TRUE(odometry.open(c.encoders, c.compass, sys, key, error)) << error;
    EXPECT_EQ(odometry.source(), nullptr);
    EXPECT_TRUE(sys.log.empty());  // nothing was opened
}

// A camera robot with a compass and no encoders: the compass heads visual
// odometry's turns (the engine's CompassHeading, compass_gain_per_s), and each
// template keeps the heading the compass read when it was learned (a frame
// whose reading fails has none, and turns by the camera alone; the daemon
// warns once per run of failed reads, and its status counts them).
TEST(FrameLoop, ACompassWithoutEncodersHeadsTheTemplatesOfAVisualOdometryRobot) {
    const DaemonConfig c = load("[compass]\nchip = \"qmc5883l\"\n");
    ASSERT_TRUE(c.visual_odometry);
    FakeRobotSys sys;
    RobotOdometry odometry;
    std::string key, error;
    ASSERT_TRUE(odometry.open(c.encoders, c.compass, sys, key, error)) << key << ": " << error;
    ASSERT_NE(odometry.source(), nullptr);
    ScriptedFrames camera(40), same_camera(40);
    drivers::GreyFrame frame, same_frame;
    frame.allocate(camera.width(), camera.height());
    same_frame.allocate(camera.width(), camera.height());
    Engine engine(c.engine.params, c.robot_id, camera.width(), camera.height());
    Engine blind(c.engine.params, c.robot_id, camera.width(), camera.height());
    FrameLoop loop(camera, odometry.source(), frame, engine);
    FrameLoop blind_loop(same_camera, nullptr, same_frame, blind);
    std::vector<double> learned;  // the heading each template was learned at (NaN: none read)
    CompassWatch watch;
    CompassHeading expected;
    int headed_turns = 0;  // frames the compass changed the camera's turn on
    std::vector<int> warned_at;
    const auto unread = [](int i) { return i == 7 || i == 20 || i == 21; };
    for (int i = 0; i < 40; ++i) {
        const double heading = std::remainder(0.1 * i, 2.0 * kPi);
        sys.set_heading(heading);
        if (unread(i)) sys.hold_compass();
        ASSERT_EQ(loop.step(), StepResult::kProcessed) << i;
        ASSERT_EQ(blind_loop.step(), StepResult::kProcessed) << i;
        const FrameResult& r = loop.last();
        EXPECT_TRUE(r.odometry.visual) << i;
        EXPECT_EQ(r.odometry.vtrans, blind_loop.last().odometry.vtrans) << i;
        EXPECT_EQ(r.odometry.vrot, expected.fuse(blind_loop.last().odometry.vrot, r.odometry.compass, r.dt,
                                                 c.engine.params.vo.compass_gain_per_s))
            << i;
        headed_turns += r.odometry.vrot != blind_loop.last().odometry.vrot ? 1 : 0;
        if (unread(i)) EXPECT_TRUE(std::isnan(r.odometry.compass)) << i;
        else EXPECT_NEAR(r.odometry.compass, heading, 1e-3) << i;
        if (r.new_template) learned.push_back(r.odometry.compass);
        if (watch.failing_started(*odometry.compass_stats())) warned_at.push_back(i);
    }
    EXPECT_EQ(warned_at, (std::vector<int>{7, 20})) << "one warning per run of failed reads";
    EXPECT_GT(headed_turns, 30);
    const TemplateStore& templates = engine.map().templates();
    ASSERT_EQ(templates.size(), learned.size());
    ASSERT_GT(templates.size(), 3u);
    for (std::uint32_t k = 0; k < templates.size(); ++k) {
        if (std::isnan(learned[k])) EXPECT_TRUE(std::isnan(templates.info(k).compass)) << k;
        else EXPECT_NEAR(templates.info(k).compass, learned[k], 1e-6) << k;
        EXPECT_TRUE(std::isnan(blind.map().templates().info(k).compass)) << k;
    }
    EXPECT_EQ(odometry.compass_stats()->reads, 40u);
    EXPECT_EQ(odometry.compass_stats()->failures, 3u);
    char status[64];
    compass_status(status, sizeof status, *odometry.compass_stats());
    EXPECT_STREQ(status, ", compass failed 3 of 40 reads");
}

TEST(FrameLoop, AnEncoderInterfaceThatCannotBeOpenedNamesItsKey) {
    DaemonConfig c = load(can_encoders());
    drivers::testing::FakeSys sys;  // no CAN: socket() fails
    FakeRobotSys robot;             // (both outlive the odometry that uses them)
    RobotOdometry odometry;
    std::string key, error;
    EXPECT_FALSE(odometry.open(c.encoders, c.compass, sys, key, error));
    EXPECT_EQ(key, "can_interface");
    EXPECT_NE(error.find("can0"), std::string::npos) << error;
    c = load(can_encoders() + "[compass]\nchip = \"hmc5883l\"\ni2c_bus = \"/dev/i2c-9\"\n");
    EXPECT_FALSE(odometry.open(c.encoders, c.compass, robot, key, error));
    EXPECT_EQ(key, "i2c_bus");
    EXPECT_NE(error.find("/dev/i2c-9"), std::string::npos) << error;
    c = load(can_encoders() + "[compass]\nchip = \"hmc5883l\"\n");  // the bus has a QMC5883L
    EXPECT_FALSE(odometry.open(c.encoders, c.compass, robot, key, error));
    EXPECT_EQ(key, "chip");
}

// The host's path: a replayed recording drives the engine with its own odometry.
TEST(FrameLoop, ARecordingUsesItsRecordedOdometry) {
    drivers::SimPlayback sim(drivers::real_sys(), 0.0);
    std::string error;
    ASSERT_TRUE(sim.open("loop", "", 1, error)) << error;
    drivers::GreyFrame frame;
    frame.allocate(sim.width(), sim.height());
    DaemonConfig c = load("");
    Engine engine(c.engine.params, 0, sim.width(), sim.height());
    FrameLoop loop(sim, &sim.odometry(), frame, engine);
    int moving = 0;
    for (int i = 0; i < 50; ++i) {
        ASSERT_EQ(loop.step(), StepResult::kProcessed);
        const drivers::Motion recorded = sim.odometry().motion_until(frame.t);
        EXPECT_EQ(loop.last().odometry.vtrans, recorded.vtrans) << i;
        EXPECT_EQ(loop.last().odometry.vrot, recorded.vrot) << i;
        moving += recorded.vtrans > 0.0;
    }
    EXPECT_GT(moving, 40);
}

// A recording replayed with visual odometry (odometry = "visual"): the camera
// moves the robot, the recording's compass heads its templates.
TEST(FrameLoop, ARecordingOnVisualOdometryKeepsItsCompass) {
    drivers::SimPlayback sim(drivers::real_sys(), 0.0), same(drivers::real_sys(), 0.0);
    std::string error;
    ASSERT_TRUE(sim.open("loop", "", 1, error)) << error;
    ASSERT_TRUE(same.open("loop", "", 1, error)) << error;
    drivers::GreyFrame frame, same_frame;
    frame.allocate(sim.width(), sim.height());
    same_frame.allocate(sim.width(), sim.height());
    DaemonConfig c = load("");
    Engine engine(c.engine.params, 0, sim.width(), sim.height());
    Engine blind(c.engine.params, 0, sim.width(), sim.height());
    drivers::CompassOf compass(sim.odometry());
    FrameLoop loop(sim, &compass, frame, engine);
    FrameLoop blind_loop(same, nullptr, same_frame, blind);
    CompassHeading expected;  // the recording's compass heads the camera's turns
    int headed = 0;
    for (int i = 0; i < 50; ++i) {
        ASSERT_EQ(loop.step(), StepResult::kProcessed);
        ASSERT_EQ(blind_loop.step(), StepResult::kProcessed);
        const Odometry& o = loop.last().odometry;
        EXPECT_TRUE(o.visual) << i;
        EXPECT_EQ(o.vtrans, blind_loop.last().odometry.vtrans) << i;
        EXPECT_EQ(o.vrot, expected.fuse(blind_loop.last().odometry.vrot, o.compass, loop.last().dt,
                                        c.engine.params.vo.compass_gain_per_s))
            << i;
        headed += std::isfinite(o.compass) ? 1 : 0;
    }
    EXPECT_EQ(headed, 50) << "the recording's compass";
    ASSERT_GT(engine.map().templates().size(), 2u);
    EXPECT_TRUE(std::isfinite(engine.map().templates().info(0).compass));
    EXPECT_TRUE(std::isnan(blind.map().templates().info(0).compass));
}

}  // namespace
}  // namespace ratslam::daemon
