// Counts heap allocations in the daemon's per-frame path: FrameLoop::step(),
// what ratslamd's event loop calls at each frame, after a warm-up, for a few
// hundred frames: replaying the simulator (recorded odometry, and visual
// odometry), and a camera with CAN encoders fused with a compass or GPIO
// encoders (fakes). None may allocate. Snapshot writing (on a timer, at the
// end, on SIGTERM) is not part of the frame path; it is excluded here and
// allocates (docs/daemon.md).
#include <gtest/gtest.h>

#include <memory>
#include <string>

#include "counting_allocator.hpp"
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
using ratslam::testing::allocations_in;

constexpr int kWarmUp = 20, kCounted = 400;

DaemonConfig load(const std::string& tables) {
    daemon_test::TempDir dir;
    const auto file = dir / "ratslamd.toml";
    daemon_test::write_text(file, "[daemon]\nstate_directory = \"/s\"\nsource = \"camera\"\n" + tables +
                                      "[ratslam]\ntemplate_x_size = 32\ntemplate_y_size = 12\nvt_shift_match = 4\n"
                                      "pc_dim_xy = 30\n");
    DaemonConfig c;
    std::string error;
    EXPECT_TRUE(load_daemon_config(file.string(), c, error)) << error;
    return c;
}

TEST(DaemonNoAllocation, TheCounterSeesAnAllocation) {
    static int* volatile sink;
    EXPECT_GT(allocations_in([] {
                  sink = new int(1);
                  delete sink;
              }),
              0);
}

void replay_without_allocating(bool visual) {
    drivers::SimPlayback sim(drivers::real_sys(), 0.0);
    std::string error;
    ASSERT_TRUE(sim.open("loop", "", 1, error)) << error;
    drivers::GreyFrame frame;
    frame.allocate(sim.width(), sim.height());
    const DaemonConfig c = load("");
    Engine engine(c.engine.params, 0, sim.width(), sim.height());
    FrameLoop loop(sim, visual ? nullptr : &sim.odometry(), frame, engine);
    for (int i = 0; i < kWarmUp; ++i) ASSERT_EQ(loop.step(), StepResult::kProcessed);
    long during = 0;
    for (int i = 0; i < kCounted; ++i) {
        StepResult r = StepResult::kNone;
        during += allocations_in([&] { r = loop.step(); });
        ASSERT_EQ(r, StepResult::kProcessed) << i;
    }
    EXPECT_EQ(during, 0) << "allocations in " << kCounted << " frames";
    EXPECT_GT(engine.map().templates().size(), 10u);  // it mapped
    EXPECT_GT(engine.map().experiences().size(), 10u);
}

TEST(DaemonNoAllocation, ReplayingWithRecordedOdometry) { replay_without_allocating(false); }
TEST(DaemonNoAllocation, ReplayingWithVisualOdometry) { replay_without_allocating(true); }

// A camera robot on the fake CAN bus and I2C compass (and `edges` for GPIO
// encoders), its frame loop set up as the daemon sets it up.
struct CameraRig {
    FakeRobotSys sys;
    RobotOdometry odometry;
    ScriptedFrames camera{kWarmUp + kCounted};
    drivers::GreyFrame frame;
    std::unique_ptr<Engine> engine;
    std::unique_ptr<FrameLoop> loop;

    // False, with the failure reported, when the configuration's odometry does not open.
    bool open(const DaemonConfig& c, drivers::EdgeEventSource* edges = nullptr) {
        sys.logging = false;
        std::string key, error;
        if (!odometry.open(c.encoders, c.compass, sys, key, error, edges)) {
            ADD_FAILURE() << key << ": " << error;
            return false;
        }
        frame.allocate(camera.width(), camera.height());
        engine = std::make_unique<Engine>(c.engine.params, c.robot_id, camera.width(), camera.height());
        loop = std::make_unique<FrameLoop>(camera, odometry.source(), frame, *engine);
        return true;
    }

    // Steps kWarmUp + kCounted frames, `feed(i)` giving frame i's input just
    // before it (inside the count); the allocations of the counted frames, or
    // -1 (with a failure) when a frame was not processed.
    template <class Feed>
    long allocations_after_warm_up(Feed feed) {
        long during = 0;
        for (int i = 0; i < kWarmUp + kCounted; ++i) {
            StepResult r = StepResult::kNone;
            const long n = allocations_in([&] {
                feed(i);
                r = loop->step();
            });
            if (r != StepResult::kProcessed) {
                ADD_FAILURE() << "frame " << i << " not processed";
                return -1;
            }
            if (i >= kWarmUp) during += n;
        }
        return during;
    }
};

TEST(DaemonNoAllocation, CameraWithCanEncodersAndCompass) {
    CameraRig rig;
    ASSERT_TRUE(rig.open(load(
        "[encoders]\nbackend = \"can\"\ncounts_per_revolution = 1000\nwheel_radius_m = 0.05\ntrack_width_m = 0.2\n"
        "can_left_id = 0x201\ncan_right_id = 0x201\ncan_right_offset = 4\ncan_width = 4\ncan_signed = true\n"
        "[compass]\nchip = \"qmc5883l\"\n")));
    std::int32_t left = 0, right = 0;
    const long during = rig.allocations_after_warm_up([&](int i) {
        left += 60;
        right += 70;  // a wide circle
        rig.sys.report_counts(left, right);
        rig.sys.set_heading(0.01 * i);
    });
    EXPECT_EQ(during, 0) << "allocations in " << kCounted << " frames";
    EXPECT_GT(rig.loop->last().odometry.vtrans, 0.0);
    EXPECT_EQ(rig.odometry.compass_stats()->failures, 0u);
}

TEST(DaemonNoAllocation, CameraWithACompassAndVisualOdometry) {
    CameraRig rig;
    ASSERT_TRUE(rig.open(load("[compass]\nchip = \"qmc5883l\"\n")));
    const long during = rig.allocations_after_warm_up([&](int i) { rig.sys.set_heading(0.01 * i); });
    EXPECT_EQ(during, 0) << "allocations in " << kCounted << " frames";
    EXPECT_TRUE(rig.loop->last().odometry.visual);
    EXPECT_EQ(rig.odometry.compass_stats()->reads, static_cast<std::uint64_t>(kWarmUp + kCounted));
    EXPECT_EQ(rig.odometry.compass_stats()->failures, 0u);
}

TEST(DaemonNoAllocation, CameraWithGpioEncoders) {
    CameraRig rig;
    FakeEdges edges;
    ASSERT_TRUE(rig.open(
        load("[encoders]\nbackend = \"gpiod\"\ncounts_per_revolution = 1000\nwheel_radius_m = 0.05\ntrack_width_m = 0.2\n"),
        &edges));
    const long during = rig.allocations_after_warm_up([&](int) {
        edges.turn(false, 40);
        edges.turn(true, 44);
    });
    EXPECT_EQ(during, 0) << "allocations in " << kCounted << " frames";
    EXPECT_GT(rig.loop->last().odometry.vtrans, 0.0);
}

}  // namespace
}  // namespace ratslam::daemon
