// End-to-end runs of the `ratslam` executable: sim -> replay -> eval on the loop
// scenario, determinism of replay, and the real KITTI excerpt.
#include <cmath>
#include <sstream>

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include "tool_test_util.hpp"

namespace ratslam::tools_test {
namespace {

using ::testing::HasSubstr;

// The replay outputs docs/formats.md promises.
const char* const kReplayFiles[] = {"experiences.csv", "links.csv", "trajectory.tum", "loop_closures.csv",
                                    "summary.txt",     "summary.json", "map.rsm"};

TEST(ToolsEndToEnd, LoopScenarioClosesTheLoopAndBeatsOdometry) {
    TempDir t;
    const fs::path logs = t / "logs";
    const fs::path dataset = simulate_loop(t / "sim", 1);
    ASSERT_FALSE(dataset.empty());
    const std::size_t frames = dataset_frames(dataset);
    ASSERT_GT(frames, 500u);
    ASSERT_TRUE(fs::is_regular_file(dataset / "groundtruth.csv"));
    ASSERT_TRUE(fs::is_regular_file(dataset / "config.ini"));

    const fs::path map = t / "map";
    RunResult r = run_ratslam({"replay", dataset.string(), "--out", map.string(), "--no-progress"}, logs);
    ASSERT_EQ(r.code, 0) << r.err;
    for (const char* name : kReplayFiles) EXPECT_TRUE(fs::is_regular_file(map / name)) << name;
    // Without --config the dataset's config.ini is used, and the tool says so.
    EXPECT_THAT(r.err, HasSubstr("config.ini"));

    const nlohmann::json summary = read_json(map / "summary.json");
    ASSERT_TRUE(summary.is_object()) << read_text(map / "summary.json");
    EXPECT_EQ(summary.at("frames").get<std::size_t>(), frames);
    const auto closures = summary.at("loop_closures").get<unsigned>();
    EXPECT_GT(closures, 0u) << "the replay never closed the loop";
    EXPECT_GT(summary.at("experiences").get<unsigned>(), 10u);
    // loop_closures.csv holds one row per closure; trajectory.tum one line per frame.
    EXPECT_EQ(read_lines(map / "loop_closures.csv").size(), closures + 1);
    EXPECT_EQ(read_lines(map / "trajectory.tum").size(), frames);
    EXPECT_EQ(read_lines(map / "experiences.csv").size(), summary.at("experiences").get<std::size_t>() + 1);
    EXPECT_EQ(read_lines(map / "links.csv").size(), summary.at("links").get<std::size_t>() + 1);

    const fs::path eval_json = t / "eval.json";
    r = run_ratslam({"eval", map.string(), "--truth", dataset.string(), "--json", eval_json.string()}, logs);
    ASSERT_EQ(r.code, 0) << r.err;
    const nlohmann::json e = read_json(eval_json);
    ASSERT_TRUE(e.is_object()) << read_text(eval_json);
    EXPECT_EQ(e.at("map").at("matched").get<std::size_t>(), frames);
    EXPECT_EQ(e.at("counts").at("loop_closures").get<unsigned>(), closures);
    const double map_ate = e.at("map").at("ate_se2").at("rmse").get<double>();
    const double odo_ate = e.at("odometry").at("ate_se2").at("rmse").get<double>();
    RecordProperty("map_ate_se2_rmse", std::to_string(map_ate));
    RecordProperty("odometry_ate_se2_rmse", std::to_string(odo_ate));
    EXPECT_GT(odo_ate, 0.5) << "the scenario's odometry should drift noticeably";
    EXPECT_LT(map_ate, 0.25 * odo_ate) << "map ATE " << map_ate << " m vs odometry-only " << odo_ate << " m";
    // Every closure the replay claims is a true revisit.
    EXPECT_EQ(e.at("loop_closures").at("correct").get<unsigned>(), closures);
}

// exp_step_keeps_travel on lab seed 23, robot A with its own wheels: the
// end of its first turn sees its start view from 1.06 m short of the start
// and makes a second experience of it there; its second turn steps back onto
// that experience from 1.1 m past it. Put on it (0, OpenRatSLAM) the robot
// loses that travel and the map bends (trajectory ATE 0.358 m against 0.063 m).
TEST(ToolsEndToEnd, LabRobotAKeepsItsTravelPastItsStartViewsFirstSightAndCountsIt) {
    TempDir t;
    const fs::path logs = t / "logs";
    RunResult r =
        run_ratslam({"sim", "lab", "--out", (t / "sim").string(), "--seed", "23", "--wheels", "own"}, logs);
    ASSERT_EQ(r.code, 0) << r.err;
    const fs::path a = t / "sim" / "A";
    auto replay = [&](int keep) {
        const fs::path out = t / ("keep" + std::to_string(keep));
        const RunResult rr = run_ratslam({"replay", a.string(), "--out", out.string(), "--set",
                                          "exp_step_keeps_travel=" + std::to_string(keep), "--quiet", "--no-progress"},
                                         logs);
        EXPECT_EQ(rr.code, 0) << rr.err;
        return out;
    };
    const fs::path kept = replay(1), lost = replay(0);
    const nlohmann::json with = read_json(kept / "summary.json"), without = read_json(lost / "summary.json");
    EXPECT_GE(with.at("steps_keeping_travel").get<unsigned>(), 1u);
    EXPECT_GT(with.at("travel_kept_m").get<double>(), 0.5);
    EXPECT_THAT(read_text(kept / "summary.txt"), HasSubstr("travel kept"));
    EXPECT_EQ(without.at("steps_keeping_travel").get<unsigned>(), 0u);
    EXPECT_EQ(without.at("travel_kept_m").get<double>(), 0.0);
    const double ate_kept = trajectory_ate(t.path(), kept, a, "kept-eval");
    const double ate_lost = trajectory_ate(t.path(), lost, a, "lost-eval");
    RecordProperty("ate_kept", std::to_string(ate_kept));
    RecordProperty("ate_lost", std::to_string(ate_lost));
    EXPECT_LT(ate_kept, 0.5 * ate_lost) << "kept " << ate_kept << " m, put on the experience " << ate_lost << " m";
}

TEST(ToolsEndToEnd, EvalOfTheMapFileMatchesEvalOfTheReplayDirectory) {
    TempDir t;
    const fs::path logs = t / "logs";
    const fs::path dataset = simulate_loop(t / "sim", 1);
    ASSERT_FALSE(dataset.empty());
    const fs::path map = t / "map";
    RunResult r = run_ratslam({"replay", dataset.string(), "--out", map.string(), "--no-progress"}, logs);
    ASSERT_EQ(r.code, 0) << r.err;
    r = run_ratslam({"eval", map.string(), "--truth", dataset.string(), "--json", (t / "dir.json").string()}, logs);
    ASSERT_EQ(r.code, 0) << r.err;
    r = run_ratslam({"eval", (map / "map.rsm").string(), "--truth", dataset.string(), "--json",
                     (t / "file.json").string()},
                    logs);
    ASSERT_EQ(r.code, 0) << r.err;
    EXPECT_THAT(r.out, HasSubstr("the experiences only"));
    const nlohmann::json dir = read_json(t / "dir.json"), file = read_json(t / "file.json");
    ASSERT_TRUE(file.is_object()) << read_text(t / "file.json");
    // The same experiences from the binary file as from experiences.csv.
    const nlohmann::json &a = dir.at("experience_map"), &b = file.at("experience_map");
    EXPECT_EQ(b.at("experiences"), a.at("experiences"));
    EXPECT_EQ(b.at("matched"), a.at("matched"));
    EXPECT_GT(b.at("matched").get<int>(), 10);
    EXPECT_NEAR(b.at("ate_se2").at("rmse").get<double>(), a.at("ate_se2").at("rmse").get<double>(), 1e-4);
    EXPECT_TRUE(file.at("map").is_null()) << "a map file has no trajectory";
    // A damaged map file: exit 1, the message names it, no report written.
    std::string bytes = read_text(map / "map.rsm");
    bytes[bytes.size() / 2] ^= 0x40;
    write_text(t / "bad.rsm", bytes);
    r = run_ratslam({"eval", (t / "bad.rsm").string(), "--truth", dataset.string(), "--json",
                     (t / "bad.json").string()},
                    logs);
    EXPECT_EQ(r.code, 1);
    EXPECT_THAT(r.err, HasSubstr((t / "bad.rsm").string()));
    EXPECT_FALSE(fs::exists(t / "bad.json"));
    r = run_ratslam({"eval", (t / "missing.rsm").string(), "--truth", dataset.string()}, logs);
    EXPECT_EQ(r.code, 1);
    EXPECT_THAT(r.err, HasSubstr((t / "missing.rsm").string() + ": no such file or directory"));
}

// x,y of every row of a replay's experiences.csv.
std::vector<std::pair<double, double>> experience_positions(const fs::path& csv) {
    std::vector<std::pair<double, double>> out;
    for (const Row& r : csv_rows(csv)) out.emplace_back(r.num(4), r.num(5));
    return out;
}

// A robot that stops and stands, its camera running, has its map solved
// there (once: nothing changes while it stands), to the poses the end of its
// recording would have solved it to; the end does not solve it again.
TEST(ToolsEndToEnd, ARobotStandingStillHasItsMapSolvedThereOnceAsTheEndOfItsRecordingWould) {
    TempDir t;
    const fs::path logs = t / "logs";
    const fs::path loop = simulate_loop(t / "sim", 1);
    ASSERT_FALSE(loop.empty());
    const std::vector<std::string> odometry = read_lines(loop / "odometry.csv");
    const double dt = std::stod(odometry[2]) - std::stod(odometry[1]);
    copy_dataset_range(loop, t / "moving", 0, 800);
    copy_dataset_range(loop, t / "standing", 0, 800);
    append_standing(t / "standing", static_cast<std::size_t>(std::ceil(3.0 / dt)), dt);
    ASSERT_GT(dataset_frames(t / "standing"), 800u);
    for (const char* name : {"moving", "standing"}) {
        const RunResult r = run_ratslam({"replay", (t / name).string(), "--out", (t / name).string() + "-map",
                                         "--no-progress"},
                                        logs);
        ASSERT_EQ(r.code, 0) << r.err;
    }
    const nlohmann::json moving = read_json(t / "moving-map" / "summary.json");
    const nlohmann::json standing = read_json(t / "standing-map" / "summary.json");
    EXPECT_EQ(moving.at("solves_standing_still").get<int>(), 0);
    EXPECT_TRUE(moving.at("solve").at("solved").get<bool>());
    EXPECT_EQ(standing.at("solves_standing_still").get<int>(), 1);
    EXPECT_FALSE(standing.at("solve").at("solved").get<bool>()) << "already solved where it stood";
    EXPECT_THAT(read_text(t / "standing-map" / "summary.txt"), HasSubstr("solved standing    1 times"));
    const auto a = experience_positions(t / "moving-map" / "experiences.csv");
    const auto b = experience_positions(t / "standing-map" / "experiences.csv");
    ASSERT_EQ(a.size(), b.size()) << "standing made no experience";
    ASSERT_GT(a.size(), 20u);
    for (std::size_t i = 0; i < a.size(); ++i) {
        EXPECT_NEAR(a[i].first, b[i].first, 1e-4) << i;
        EXPECT_NEAR(a[i].second, b[i].second, 1e-4) << i;
    }
    // With exp_solve_at_rest = 0 the robot stands and relaxes.
    const RunResult r = run_ratslam({"replay", (t / "standing").string(), "--out", (t / "off").string(),
                                     "--set", "exp_solve_at_rest=0", "--no-progress"},
                                    logs);
    ASSERT_EQ(r.code, 0) << r.err;
    const nlohmann::json off = read_json(t / "off" / "summary.json");
    EXPECT_EQ(off.at("solves_standing_still").get<int>(), 0);
    EXPECT_FALSE(off.at("solve").at("solved").get<bool>());
}

TEST(ToolsEndToEnd, ReplayIsDeterministic) {
    TempDir t;
    const fs::path logs = t / "logs";
    const fs::path dataset = simulate_loop(t / "sim", 1);
    ASSERT_FALSE(dataset.empty());
    for (const char* out : {"run1", "run2"}) {
        const RunResult r =
            run_ratslam({"replay", dataset.string(), "--out", (t / out).string(), "--no-progress", "--quiet"}, logs);
        ASSERT_EQ(r.code, 0) << r.err;
    }
    for (const char* name : {"experiences.csv", "links.csv", "trajectory.tum", "loop_closures.csv", "map.rsm"}) {
        const std::string a = read_text(t / "run1" / name), b = read_text(t / "run2" / name);
        EXPECT_FALSE(a.empty()) << name;
        EXPECT_TRUE(a == b) << name << " differs between two replays of the same dataset";
    }
}

// Matching on two threads (vt_match_threads = 2) changes nothing in the map:
// the same files, byte for byte, as the default one thread.
TEST(ToolsEndToEnd, ReplayOnTwoMatchingThreadsMakesTheSameMap) {
    TempDir t;
    const fs::path logs = t / "logs";
    const fs::path dataset = simulate_loop(t / "sim", 1);
    ASSERT_FALSE(dataset.empty());
    const std::string ini = read_text(dataset / "config.ini");
    const std::size_t section = ini.find("[ratslam]\n");
    ASSERT_NE(section, std::string::npos) << ini;
    std::string threaded = ini;
    threaded.insert(section + std::string("[ratslam]\n").size(), "vt_match_threads=2\n");
    write_text(t / "one.ini", ini);
    write_text(t / "two.ini", threaded);
    for (const char* run : {"one", "two"}) {
        const RunResult r = run_ratslam({"replay", dataset.string(), "--config", (t / (std::string(run) + ".ini")).string(),
                                         "--out", (t / run).string(), "--no-progress", "--quiet"},
                                        logs);
        ASSERT_EQ(r.code, 0) << r.err;
    }
    // The effective configuration records the setting.
    EXPECT_NE(read_text(t / "two" / "config.toml").find("vt_match_threads = 2"), std::string::npos);
    EXPECT_NE(read_text(t / "one" / "config.toml").find("vt_match_threads = 1"), std::string::npos);
    for (const char* name : {"experiences.csv", "links.csv", "trajectory.tum", "loop_closures.csv", "map.rsm"}) {
        const std::string a = read_text(t / "one" / name), b = read_text(t / "two" / name);
        EXPECT_FALSE(a.empty()) << name;
        EXPECT_TRUE(a == b) << name << " differs between one and two matching threads";
    }
    const nlohmann::json summary = read_json(t / "two" / "summary.json");
    ASSERT_TRUE(summary.is_object());
    EXPECT_GT(summary.at("loop_closures").get<unsigned>(), 0u);
}

// Heading of a TUM line's quaternion (a rotation about z).
double tum_heading(const std::string& line, double* x, double* y) {
    std::istringstream in(line);
    double t = 0, z = 0, qx = 0, qy = 0, qz = 0, qw = 1;
    in >> t >> *x >> *y >> z >> qx >> qy >> qz >> qw;
    return 2.0 * std::atan2(qz, qw);
}

TEST(ToolsEndToEnd, Kitti07FollowsTheGroundTruth) {
    const fs::path dataset = fs::path(RATSLAM_SHARED_DIR) / "datasets" / "kitti07-160";
    if (!fs::is_regular_file(dataset / "odometry.csv") || !fs::is_directory(dataset / "frames"))
        GTEST_SKIP() << "KITTI excerpt not found at " << dataset;
    const fs::path config = fs::path(RATSLAM_SOURCE_DIR) / "config" / "kitti.toml";
    ASSERT_TRUE(fs::is_regular_file(config)) << config;

    TempDir t;
    const fs::path logs = t / "logs";
    const fs::path out = t / "k";
    RunResult r = run_ratslam(
        {"replay", dataset.string(), "--config", config.string(), "--out", out.string(), "--no-progress"}, logs);
    ASSERT_EQ(r.code, 0) << r.err;
    const nlohmann::json summary = read_json(out / "summary.json");
    ASSERT_TRUE(summary.is_object());
    EXPECT_EQ(summary.at("frames").get<std::size_t>(), 160u);
    EXPECT_EQ(summary.at("loop_closures").get<unsigned>(), 0u) << "no place is revisited in these frames";
    const std::vector<std::string> traj = read_lines(out / "trajectory.tum");
    ASSERT_EQ(traj.size(), 160u);

    const fs::path eval_json = t / "eval.json";
    r = run_ratslam({"eval", out.string(), "--truth", dataset.string(), "--json", eval_json.string()}, logs);
    ASSERT_EQ(r.code, 0) << r.err;
    const nlohmann::json e = read_json(eval_json);
    ASSERT_TRUE(e.is_object());
    EXPECT_EQ(e.at("map").at("matched").get<std::size_t>(), 160u);
    const double ate = e.at("map").at("ate_se2").at("rmse").get<double>();
    RecordProperty("kitti_ate_se2_rmse", std::to_string(ate));
    EXPECT_LT(ate, 2.0) << "the trajectory does not follow the ground truth";

    // The shape: the same length (90.6 m) and the same turns (the heading swings
    // by the same amount) as the ground truth.
    const std::vector<std::string> gt = read_lines(dataset / "groundtruth.csv");
    ASSERT_EQ(gt.size(), 161u);
    double gt_len = 0, gt_swing = 0, px = 0, py = 0, th0 = 0;
    for (std::size_t i = 1; i < gt.size(); ++i) {
        double tt = 0, x = 0, y = 0, th = 0;
        ASSERT_EQ(std::sscanf(gt[i].c_str(), "%lf,%lf,%lf,%lf", &tt, &x, &y, &th), 4) << gt[i];
        if (i == 1) th0 = th;
        if (i > 1) gt_len += std::hypot(x - px, y - py);
        gt_swing = std::max(gt_swing, std::fabs(std::remainder(th - th0, 2 * M_PI)));
        px = x;
        py = y;
    }
    double len = 0, swing = 0;
    for (std::size_t i = 0; i < traj.size(); ++i) {
        double x = 0, y = 0;
        const double th = tum_heading(traj[i], &x, &y);
        if (i == 0) th0 = th;
        if (i > 0) len += std::hypot(x - px, y - py);
        swing = std::max(swing, std::fabs(std::remainder(th - th0, 2 * M_PI)));
        px = x;
        py = y;
    }
    EXPECT_GT(gt_len, 80.0);
    EXPECT_GT(gt_swing, 0.5 * M_PI * 0.8) << "the ground truth should contain a ~90 degree turn";
    EXPECT_NEAR(len, gt_len, 0.05 * gt_len);
    EXPECT_NEAR(swing, gt_swing, 10.0 * M_PI / 180.0);
}

}  // namespace
}  // namespace ratslam::tools_test
