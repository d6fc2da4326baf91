#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <string>
#include <utility>
#include <vector>

#include "ratslam_sim/cli.hpp"
#include "ratslam_sim/scenarios.hpp"
#include "test_util.hpp"

namespace {

struct Result {
    int code;
    std::string out;
    std::string err;
};

Result run(std::vector<std::string> args) {
    args.insert(args.begin(), "sim");
    std::vector<char*> argv;
    for (auto& a : args) argv.push_back(a.data());
    argv.push_back(nullptr);
    testing::internal::CaptureStdout();
    testing::internal::CaptureStderr();
    const int code = ratslam::sim::cli_main(static_cast<int>(args.size()), argv.data());
    Result r{code, testing::internal::GetCapturedStdout(), testing::internal::GetCapturedStderr()};
    return r;
}

}  // namespace

TEST(Cli, BadArgumentsExitTwoWithAMessage) {
    struct Case {
        std::vector<std::string> args;
        std::string message;
    };
    const std::vector<Case> cases = {
        {{}, "missing SCENARIO"},
        {{"loop"}, "missing --out"},
        {{"nosuch", "--out", "/tmp/x"}, "unknown scenario 'nosuch'"},
        {{"loop", "--out"}, "--out needs"},
        {{"loop", "--out", "/tmp/x", "--seed", "abc"}, "not a non-negative integer"},
        {{"loop", "--out", "/tmp/x", "--seed", "-3"}, "not a non-negative integer"},
        {{"loop", "--out", "/tmp/x", "--seed"}, "--seed needs"},
        {{"loop", "--out", "/tmp/x", "--frobnicate"}, "unknown option '--frobnicate'"},
        {{"loop", "lab", "--out", "/tmp/x"}, "unexpected argument 'lab'"},
        {{"loop", "--out", "/tmp/x", "--compass-bias-deg"}, "--compass-bias-deg needs ROBOT=DEG"},
        {{"loop", "--out", "/tmp/x", "--compass-bias-deg", "A"}, "'A' is not ROBOT=DEG"},
        {{"loop", "--out", "/tmp/x", "--compass-bias-deg", "=10"}, "'=10' is not ROBOT=DEG"},
        {{"loop", "--out", "/tmp/x", "--compass-bias-deg", "A="}, "'A=' is not ROBOT=DEG"},
        {{"loop", "--out", "/tmp/x", "--compass-bias-deg", "A=ten"}, "'A=ten' is not ROBOT=DEG"},
        {{"loop", "--out", "/tmp/x", "--compass-bias-deg", "A=10x"}, "'A=10x' is not ROBOT=DEG"},
        {{"loop", "--out", "/tmp/x", "--compass-bias-deg", "A=180.5"}, "DEG from -180 to 180"},
        {{"loop", "--out", "/tmp/x", "--compass-bias-deg", "A=nan"}, "'A=nan' is not ROBOT=DEG"},
        {{"loop", "--out", "/tmp/x", "--compass-bias-deg", "B=10"}, "scenario 'loop' has no robot 'B' (robots: A)"},
        {{"loop", "--out", "/tmp/x", "--wheels"}, "--wheels needs shared or own"},
        {{"loop", "--out", "/tmp/x", "--wheels", "mine"}, "'mine' is neither shared nor own"},
        {{"loop", "--out", "/tmp/x", "--wheels="}, "'' is neither shared nor own"},
    };
    for (const Case& c : cases) {
        const Result r = run(c.args);
        EXPECT_EQ(r.code, 2) << c.message;
        EXPECT_NE(r.err.find(c.message), std::string::npos) << r.err;
        EXPECT_NE(r.err.find("usage:"), std::string::npos);
    }
}

TEST(Cli, ListAndHelp) {
    Result r = run({"--list"});
    EXPECT_EQ(r.code, 0);
    for (const char* s : {"loop", "circle", "lab", "roads", "aliased"}) EXPECT_NE(r.out.find(s), std::string::npos);
    r = run({"--help"});
    EXPECT_EQ(r.code, 0);
    EXPECT_NE(r.out.find("usage:"), std::string::npos);
}

TEST(Cli, IoErrorExitsOneNamingThePath) {
    simtest::TempDir tmp;
    { std::ofstream(tmp / "file") << "x"; }
    const Result r = run({"loop", "--out", tmp / "file/out"});
    EXPECT_EQ(r.code, 1);
    EXPECT_NE(r.err.find(tmp / "file"), std::string::npos) << r.err;
}

TEST(Cli, ACompassBiasTurnsOnlyThatRobotsCompassReadings) {
    // The bias is added to the very readings the robot's compass gives
    // without it: the noise draws and the odometry are the same (the frames
    // do not depend on the compass).
    simtest::TempDir tmp;
    const Result r = run({"lab", "--out", tmp / "out", "--compass-bias-deg", "B=-30", "--compass-bias-deg=A=12.5"});
    ASSERT_EQ(r.code, 0) << r.err;
    ratslam::sim::Scenario sc;
    ASSERT_TRUE(ratslam::sim::build_scenario("lab", 1, sc));
    const double kDeg = 3.14159265358979323846 / 180.0;
    for (const auto& [robot, bias] : {std::pair<std::string, double>{"A", 12.5}, {"B", -30.0}, {"single", 0.0}}) {
        const ratslam::sim::RobotRun* run = nullptr;
        for (const auto& x : sc.runs)
            if (x.name == robot) run = &x;
        ASSERT_NE(run, nullptr) << robot;
        const auto plain = ratslam::sim::drive(run->route, run->robot, run->odometry, run->compass, run->seed);
        const simtest::Csv compass = simtest::read_csv(tmp / ("out/" + robot + "/compass.csv"));
        ASSERT_EQ(compass.rows.size(), plain.size()) << robot;
        for (std::size_t i = 0; i < plain.size(); ++i) {
            const double off = std::remainder(compass.rows[i][1] - plain[i].compass, 2.0 * 3.14159265358979323846);
            ASSERT_NEAR(off, bias * kDeg, 1e-6) << robot << ", row " << i;
        }
        EXPECT_EQ(simtest::read_file(tmp / ("out/" + robot + "/odometry.csv")), ratslam::sim::odometry_csv(plain)) << robot;
        EXPECT_EQ(simtest::read_file(tmp / ("out/" + robot + "/SOURCE.md")).find("bias -0.5236 rad") != std::string::npos,
                  robot == "B");
    }
    const std::string listing = simtest::read_file(tmp / "out/scenario.txt");
    EXPECT_NE(listing.find("A.compass_bias_deg=12.5\n"), std::string::npos) << listing;
    EXPECT_NE(listing.find("B.compass_bias_deg=-30\n"), std::string::npos) << listing;
    EXPECT_EQ(listing.find("single.compass_bias_deg"), std::string::npos) << listing;
}

TEST(Cli, OwnWheelsGiveEachRobotItsOwnOdometryErrors) {
    // Each recording's odometry is exactly what its robot drives with its own
    // wheels; the frames and the compass do not depend on the wheels.
    simtest::TempDir tmp;
    ASSERT_EQ(run({"lab", "--out", tmp / "shared"}).code, 0);
    const Result r = run({"lab", "--out", tmp / "own", "--wheels", "own"});
    ASSERT_EQ(r.code, 0) << r.err;
    ratslam::sim::Scenario sc;
    ASSERT_TRUE(ratslam::sim::build_scenario("lab", 1, sc));
    const std::string listing = simtest::read_file(tmp / "own/scenario.txt");
    for (const ratslam::sim::RobotRun& run : sc.runs) {
        // The single robot drives the whole route on robot A's wheels (its
        // noise its own): the merge is compared with A mapping it alone.
        const std::string wheels_of = run.name == "single" ? "A" : run.name;
        const ratslam::sim::OdometryNoise own = ratslam::sim::own_wheels(run.odometry, 1, wheels_of);
        const auto driven = ratslam::sim::drive(run.route, run.robot, own, run.compass, run.seed);
        const std::string robot = run.name;
        EXPECT_EQ(simtest::read_file(tmp / ("own/" + robot + "/odometry.csv")), ratslam::sim::odometry_csv(driven))
            << robot;
        EXPECT_NE(simtest::read_file(tmp / ("own/" + robot + "/odometry.csv")),
                  simtest::read_file(tmp / ("shared/" + robot + "/odometry.csv")))
            << robot;
        EXPECT_EQ(simtest::read_file(tmp / ("own/" + robot + "/compass.csv")),
                  simtest::read_file(tmp / ("shared/" + robot + "/compass.csv")))
            << robot;
        EXPECT_EQ(simtest::read_file(tmp / ("own/" + robot + "/frames/000100.pgm")),
                  simtest::read_file(tmp / ("shared/" + robot + "/frames/000100.pgm")))
            << robot;
        char line[128];
        std::snprintf(line, sizeof line, "%s.wheels=vtrans_scale %+.4f, vrot_bias %+.4f rad/s\n", robot.c_str(),
                      own.vtrans_scale, own.vrot_bias);
        EXPECT_NE(listing.find(line), std::string::npos) << listing;
    }
    EXPECT_NE(simtest::read_file(tmp / "own/single/odometry.csv"), simtest::read_file(tmp / "own/A/odometry.csv"));
    EXPECT_EQ(simtest::read_file(tmp / "shared/scenario.txt").find(".wheels="), std::string::npos);
}

TEST(Cli, GeneratesTheLoopScenario) {
    simtest::TempDir tmp;
    const Result r = run({"loop", "--out=" + (tmp / "out"), "--seed", "3"});
    ASSERT_EQ(r.code, 0) << r.err;
    EXPECT_TRUE(std::filesystem::exists(tmp / "out/A/odometry.csv"));
    EXPECT_TRUE(std::filesystem::exists(tmp / "out/A/frames/000000.pgm"));
    EXPECT_NE(simtest::read_file(tmp / "out/scenario.txt").find("seed=3"), std::string::npos);
    EXPECT_FALSE(std::filesystem::exists(tmp / "out/B"));
    // The files hold exactly the bytes the library simulates for that seed.
    ratslam::sim::Scenario sc;
    ASSERT_TRUE(ratslam::sim::build_scenario("loop", 3, sc));
    const ratslam::sim::Dataset d = ratslam::sim::simulate_run(sc, sc.runs.front());
    EXPECT_EQ(simtest::read_file(tmp / "out/A/odometry.csv"), ratslam::sim::odometry_csv(d.samples));
    EXPECT_EQ(simtest::read_file(tmp / "out/A/groundtruth.csv"), ratslam::sim::groundtruth_csv(d.samples));
    EXPECT_EQ(simtest::read_file(tmp / "out/A/compass.csv"), ratslam::sim::compass_csv(d.samples));
    EXPECT_EQ(simtest::read_file(tmp / "out/A/config.ini"), d.config_ini);
    EXPECT_EQ(simtest::read_file(tmp / "out/A/SOURCE.md"), d.source_md);
    EXPECT_EQ(simtest::read_file(tmp / "out/A/frames/000123.pgm"), ratslam::sim::encode_pgm(d.frames[123]));
    // Running again replaces the previous output in place.
    const Result again = run({"loop", "--out", tmp / "out", "--seed", "4"});
    ASSERT_EQ(again.code, 0) << again.err;
    EXPECT_NE(simtest::read_file(tmp / "out/scenario.txt").find("seed=4"), std::string::npos);
    std::size_t n = 0;
    for (const auto& e : std::filesystem::directory_iterator(tmp.path())) {
        (void)e;
        ++n;
    }
    EXPECT_EQ(n, 1u);  // no temporary or old directory left beside it
}
