#include <gtest/gtest.h>

#include <cmath>

#include "ratslam_sim/dataset.hpp"
#include "ratslam_sim/robot.hpp"
#include "ratslam_sim/scenarios.hpp"
#include "test_util.hpp"

using namespace ratslam::sim;

namespace {

constexpr double kPi = 3.141592653589793;

RobotRun loop_run() {
    Scenario sc;
    EXPECT_TRUE(build_scenario("loop", 1, sc));
    return sc.runs.front();
}

double mean(const std::vector<double>& v) {
    double s = 0;
    for (double x : v) s += x;
    return s / static_cast<double>(v.size());
}

double stddev(const std::vector<double>& v) {
    const double m = mean(v);
    double s = 0;
    for (double x : v) s += (x - m) * (x - m);
    return std::sqrt(s / static_cast<double>(v.size() - 1));
}

}  // namespace

// Noise-free odometry, written to and read back from the CSV texts, integrated
// frame by frame reproduces the ground truth: exactly (1e-6 m) with the exact
// constant-(v, w) arc per interval, and within a few centimetres with the simple
// rule th += vrot*dt; x += vtrans*dt*cos(th); y += vtrans*dt*sin(th).
TEST(Robot, NoiseFreeOdometryDeadReckonsOntoGroundTruth) {
    RobotRun run = loop_run();
    const auto samples = drive(run.route, run.robot, OdometryNoise{}, CompassNoise{}, 5);
    ASSERT_GT(samples.size(), 1000u);
    const simtest::Csv odo = simtest::parse_csv(odometry_csv(samples));
    const simtest::Csv gt = simtest::parse_csv(groundtruth_csv(samples));
    ASSERT_EQ(odo.header, "t,vtrans,vrot");
    ASSERT_EQ(gt.header, "t,x,y,th");
    ASSERT_EQ(odo.rows.size(), samples.size());
    ASSERT_EQ(gt.rows.size(), samples.size());

    double ex = gt.rows[0][1], ey = gt.rows[0][2], eth = gt.rows[0][3];  // exact arcs
    double sx = ex, sy = ey, sth = eth;                                  // simple rule
    double max_exact = 0, max_simple = 0, max_heading = 0;
    for (std::size_t i = 1; i < odo.rows.size(); ++i) {
        ASSERT_EQ(odo.rows[i][0], gt.rows[i][0]);
        const double dt = odo.rows[i][0] - odo.rows[i - 1][0];
        ASSERT_GT(dt, 0.0);
        const double v = odo.rows[i][1], w = odo.rows[i][2];
        if (std::fabs(w) > 1e-9) {
            ex += v / w * (std::sin(eth + w * dt) - std::sin(eth));
            ey -= v / w * (std::cos(eth + w * dt) - std::cos(eth));
        } else {
            ex += v * dt * std::cos(eth);
            ey += v * dt * std::sin(eth);
        }
        eth += w * dt;
        sth += w * dt;
        sx += v * dt * std::cos(sth);
        sy += v * dt * std::sin(sth);
        max_exact = std::max(max_exact, std::hypot(ex - gt.rows[i][1], ey - gt.rows[i][2]));
        max_simple = std::max(max_simple, std::hypot(sx - gt.rows[i][1], sy - gt.rows[i][2]));
        max_heading = std::max(max_heading, std::fabs(wrap_angle(eth - gt.rows[i][3])));
    }
    EXPECT_LT(max_exact, 1e-6);
    EXPECT_LT(max_heading, 1e-9);
    EXPECT_LT(max_simple, 0.05);
}

TEST(Robot, ScaleErrorBiasAndNoiseAreAsConfigured) {
    RobotRun run = loop_run();
    OdometryNoise scale;
    scale.vtrans_scale = 0.05;
    auto s = drive(run.route, run.robot, scale, CompassNoise{}, 5);
    double rep = 0, tru = 0;
    for (const Sample& x : s) {
        rep += x.vtrans;
        tru += x.vtrans_true;
        EXPECT_NEAR(x.vrot, x.vrot_true, 1e-15);
    }
    EXPECT_NEAR(rep / tru, 1.05, 1e-9);

    OdometryNoise bias;
    bias.vrot_bias = 0.02;
    s = drive(run.route, run.robot, bias, CompassNoise{}, 5);
    std::vector<double> dv;
    for (std::size_t i = 1; i < s.size(); ++i) dv.push_back(s[i].vrot - s[i].vrot_true);
    EXPECT_NEAR(mean(dv), 0.02, 1e-12);

    OdometryNoise noisy;
    noisy.vtrans_scale = 0.03;
    noisy.vtrans_sigma = 0.02;
    noisy.vrot_bias = -0.01;
    noisy.vrot_sigma = 0.03;
    CompassNoise cn;
    cn.sigma = 0.05;
    s = drive(run.route, run.robot, noisy, cn, 5);
    std::vector<double> et, er, ec;
    rep = tru = 0;
    for (std::size_t i = 1; i < s.size(); ++i) {
        et.push_back(s[i].vtrans - 1.03 * s[i].vtrans_true);
        er.push_back(s[i].vrot - s[i].vrot_true);
        ec.push_back(wrap_angle(s[i].compass - s[i].th));
        rep += s[i].vtrans;
        tru += s[i].vtrans_true;
    }
    EXPECT_NEAR(rep / tru, 1.03, 0.003);
    EXPECT_NEAR(stddev(et), 0.02, 0.002);
    EXPECT_NEAR(stddev(er), 0.03, 0.003);
    EXPECT_NEAR(mean(er), -0.01, 0.003);
    EXPECT_NEAR(stddev(ec), 0.05, 0.005);
    EXPECT_NEAR(mean(ec), 0.0, 0.005);
    // The first row's motion is ignored by consumers and is written as zero.
    EXPECT_EQ(s[0].vtrans, 0.0);
    EXPECT_EQ(s[0].vrot, 0.0);
}

TEST(Robot, MotionRespectsLimitsAndFollowsTheRoute) {
    RobotRun run = loop_run();
    const RobotParams& rp = run.robot;
    const auto s = drive(run.route, rp, OdometryNoise{}, CompassNoise{}, 1);
    const double dt = 1.0 / rp.frame_rate;
    double max_dev = 0;
    for (std::size_t i = 1; i < s.size(); ++i) {
        EXPECT_NEAR(s[i].t - s[i - 1].t, dt, 1e-9);
        EXPECT_LE(s[i].vtrans_true, rp.max_speed + 1e-12);
        EXPECT_GE(s[i].vtrans_true, 0.0);
        EXPECT_LE(std::fabs(s[i].vrot_true), rp.max_turn_rate + 1e-12);
        EXPECT_LE(std::fabs(s[i].vtrans_true - s[i - 1].vtrans_true), rp.max_accel * dt + 1e-12);
        EXPECT_LE(std::fabs(s[i].vrot_true - s[i - 1].vrot_true), rp.max_turn_accel * dt + 1e-12);
        max_dev = std::max(max_dev, run.route.distance_to({s[i].x, s[i].y}));
    }
    EXPECT_LT(max_dev, 0.1);
    const Vec2 end = run.route.points.back();
    EXPECT_LT(std::hypot(s.back().x - end.x, s.back().y - end.y), 0.1);
    // Three laps of about 21 m at up to 0.5 m/s.
    EXPECT_GT(s.size(), 1200u);
    EXPECT_LT(s.size(), 2000u);
}

TEST(Robot, SameSeedSameNoiseDifferentSeedDifferentNoise) {
    RobotRun run = loop_run();
    const auto a = drive(run.route, run.robot, run.odometry, run.compass, 42);
    const auto b = drive(run.route, run.robot, run.odometry, run.compass, 42);
    const auto c = drive(run.route, run.robot, run.odometry, run.compass, 43);
    EXPECT_EQ(odometry_csv(a), odometry_csv(b));
    EXPECT_EQ(compass_csv(a), compass_csv(b));
    EXPECT_NE(odometry_csv(a), odometry_csv(c));
    EXPECT_EQ(groundtruth_csv(a), groundtruth_csv(c));  // noise does not move the robot
}

// Rounded square 4 x 4 m, corner radius 0.5: length = 16 - 4 * (2r - pi r / 2).
TEST(Route, WaypointCornersAreRoundedArcs) {
    const std::vector<Vec2> wp = {{2, 0}, {4, 0}, {4, 4}, {0, 4}, {0, 0}, {2, 0}};
    const Route r = Route::from_waypoints(wp, 0.5);
    EXPECT_NEAR(r.length(), 16.0 - 4.0 * (1.0 - kPi / 4.0), 1e-3);
    // The corner is cut: the route passes (1 - 1/sqrt 2) * r from the corner point.
    EXPECT_NEAR(r.distance_to({4, 0}), 0.5 * (std::sqrt(2.0) - 1.0), 1e-3);
    EXPECT_NEAR(r.distance_to({3, 0}), 0.0, 1e-9);
    const Route e = Route::ellipse({0, 0}, 3, 2, 0, 2 * kPi);
    EXPECT_NEAR(e.length(), 15.8654, 2e-3);  // Ramanujan's perimeter of the 3 x 2 ellipse
}

TEST(Route, WrapAngle) {
    EXPECT_NEAR(wrap_angle(3 * kPi), kPi, 1e-12);
    EXPECT_NEAR(wrap_angle(-kPi), kPi, 1e-12);
    EXPECT_NEAR(wrap_angle(0.5 - 4 * kPi), 0.5, 1e-12);
}
