#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <string>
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
