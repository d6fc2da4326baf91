// `ratslam replay --resume MAP`: continuing a map from a saved map file.
#include <algorithm>
#include <sstream>

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include "tool_test_util.hpp"

namespace ratslam::tools_test {
namespace {

// An experiences.csv row without its pose (x, y, th change when the map relaxes):
// id, robot, seq, t and template_id.
std::string identity(const std::string& row) {
    std::istringstream in(row);
    std::string field, out;
    for (int i = 0; std::getline(in, field, ','); ++i)
        if (i < 4 || i == 7) out += field + ",";
    return out;
}

// A replay split in two at frame K (the second half resumed from the first half's
// map.rsm) ends with exactly the map of one uninterrupted replay.
TEST(ToolsResume, SplitReplayEqualsUninterruptedReplay) {
    TempDir t;
    const fs::path logs = t / "logs";
    const fs::path dataset = simulate_loop(t / "sim", 1);
    ASSERT_FALSE(dataset.empty());
    const std::size_t n = dataset_frames(dataset);
    // Split inside the second lap, after the first loop closures.
    const std::size_t k = n * 47 / 100;
    ASSERT_GT(k, 100u);
    copy_dataset_range(dataset, t / "first", 0, k);
    copy_dataset_range(dataset, t / "second", k, n - k);
    ASSERT_FALSE(HasFatalFailure());
    ASSERT_EQ(dataset_frames(t / "first"), k);
    ASSERT_EQ(dataset_frames(t / "second"), n - k);

    RunResult r = run_ratslam(
        {"replay", dataset.string(), "--out", (t / "whole").string(), "--no-progress", "--quiet"}, logs);
    ASSERT_EQ(r.code, 0) << r.err;
    // The first half stops mid-run, not at rest: its map is not solved
    // (exp_solve_at_rest), which would move it off the uninterrupted run's.
    r = run_ratslam({"replay", (t / "first").string(), "--out", (t / "half").string(), "--no-progress", "--quiet",
                     "--set", "exp_solve_at_rest=0"},
                    logs);
    ASSERT_EQ(r.code, 0) << r.err;
    r = run_ratslam({"replay", (t / "second").string(), "--resume", (t / "half" / "map.rsm").string(), "--out",
                     (t / "resumed").string(), "--no-progress", "--quiet"},
                    logs);
    ASSERT_EQ(r.code, 0) << r.err;

    // At rest after its last frame the whole run's map was solved; the half's not.
    EXPECT_TRUE(read_json(t / "whole" / "summary.json").at("solve").at("solved").get<bool>());
    EXPECT_FALSE(read_json(t / "half" / "summary.json").at("solve").at("solved").get<bool>());
    // The first half alone is a smaller map, so the comparison below is not vacuous.
    EXPECT_LT(read_lines(t / "half" / "experiences.csv").size(), read_lines(t / "whole" / "experiences.csv").size());
    for (const char* name : {"experiences.csv", "links.csv", "map.rsm"}) {
        const std::string whole = read_text(t / "whole" / name), resumed = read_text(t / "resumed" / name);
        EXPECT_FALSE(whole.empty()) << name;
        EXPECT_TRUE(whole == resumed) << name << " of the resumed replay differs from the uninterrupted one";
    }
    // The resumed session's trajectory is the tail of the uninterrupted one.
    const std::vector<std::string> whole = read_lines(t / "whole" / "trajectory.tum");
    const std::vector<std::string> resumed = read_lines(t / "resumed" / "trajectory.tum");
    ASSERT_EQ(resumed.size(), n - k);
    ASSERT_EQ(whole.size(), n);
    EXPECT_TRUE(std::equal(resumed.begin(), resumed.end(), whole.begin() + static_cast<std::ptrdiff_t>(k)));
}

// A second session through the same place, resumed from the first session's map,
// relocalises into it instead of building a second copy of the room.
TEST(ToolsResume, SecondSessionRelocalisesIntoTheMap) {
    TempDir t;
    const fs::path logs = t / "logs";
    const fs::path dataset = simulate_loop(t / "sim", 1);
    ASSERT_FALSE(dataset.empty());
    RunResult r =
        run_ratslam({"replay", dataset.string(), "--out", (t / "s1").string(), "--no-progress", "--quiet"}, logs);
    ASSERT_EQ(r.code, 0) << r.err;
    r = run_ratslam({"replay", dataset.string(), "--resume", (t / "s1" / "map.rsm").string(), "--out",
                     (t / "s2").string(), "--no-progress", "--quiet"},
                    logs);
    ASSERT_EQ(r.code, 0) << r.err;

    const nlohmann::json s1 = read_json(t / "s1" / "summary.json");
    const nlohmann::json s2 = read_json(t / "s2" / "summary.json");
    ASSERT_TRUE(s1.is_object());
    ASSERT_TRUE(s2.is_object());
    const auto e1 = s1.at("experiences").get<long>();
    const auto e2 = s2.at("experiences").get<long>();
    ASSERT_GT(e1, 10);
    ASSERT_GE(e2, e1) << "the resumed map lost experiences";
    const long new_in_session2 = e2 - e1;
    RecordProperty("session1_experiences", std::to_string(e1));
    RecordProperty("session2_new_experiences", std::to_string(new_in_session2));
    EXPECT_LT(static_cast<double>(new_in_session2), 0.3 * static_cast<double>(e1))
        << "session 2 created " << new_in_session2 << " experiences, session 1 " << e1;
    // Re-entered: session 2 follows session 1's experiences, so its
    // trajectory in the map is as true as session 1's. A lost robot, holding
    // on to one experience or building its own copy, would drift with its
    // odometry instead.
    const double ate1 = trajectory_ate(t.path(), t / "s1", dataset, "s1-eval");
    const double ate2 = trajectory_ate(t.path(), t / "s2", dataset, "s2-eval");
    RecordProperty("session1_ate", std::to_string(ate1));
    RecordProperty("session2_ate", std::to_string(ate2));
    EXPECT_LT(ate2, 1.2 * ate1) << "session 2 " << ate2 << " m, session 1 " << ate1 << " m";
    // The first session's experiences are still there, with the same identities.
    const std::vector<std::string> x1 = read_lines(t / "s1" / "experiences.csv");
    const std::vector<std::string> x2 = read_lines(t / "s2" / "experiences.csv");
    ASSERT_EQ(x1.size(), static_cast<std::size_t>(e1) + 1);
    ASSERT_EQ(x2.size(), static_cast<std::size_t>(e2) + 1);
    for (std::size_t i = 0; i < x1.size(); ++i) EXPECT_EQ(identity(x1[i]), identity(x2[i])) << "row " << i;
}

TEST(ToolsResume, ARobotMovedSinceItsMapResumesWithoutALinkFromWhereTheMapLeftIt) {
    // lab: robot A's session, then robot B's recording resumed on A's map
    // (the same robot carried 4.8 m away, to B's start). --moved makes the
    // first frame an odometry gap: the robot starts an island instead of
    // linking A's last place to B's first, and its trajectory follows the map
    // (lab seed 1: ATE 0.171 m with --moved, 1.057 m without).
    TempDir t;
    const fs::path logs = t / "logs";
    RunResult r = run_ratslam({"sim", "lab", "--out", (t / "sim").string(), "--seed", "1"}, logs);
    ASSERT_EQ(r.code, 0) << r.err;
    const fs::path a = t / "sim" / "A", b = t / "sim" / "B";
    r = run_ratslam({"replay", a.string(), "--out", (t / "s1").string(), "--no-progress", "--quiet"}, logs);
    ASSERT_EQ(r.code, 0) << r.err;
    const std::string map = (t / "s1" / "map.rsm").string();
    r = run_ratslam({"replay", b.string(), "--moved", "--out", (t / "x").string()}, logs);
    EXPECT_EQ(r.code, 2);
    EXPECT_THAT(r.err, ::testing::HasSubstr("--moved goes with --resume"));
    EXPECT_FALSE(fs::exists(t / "x"));
    for (const char* name : {"s2", "s2-moved"}) {
        std::vector<std::string> args = {"replay", b.string(), "--resume", map, "--out", (t / name).string(),
                                         "--no-progress", "--quiet"};
        if (std::string(name) == "s2-moved") args.push_back("--moved");
        r = run_ratslam(args, logs);
        ASSERT_EQ(r.code, 0) << r.err;
    }
    const nlohmann::json moved = read_json(t / "s2-moved" / "summary.json");
    EXPECT_EQ(moved.at("odometry_gaps").get<int>(), 1);
    EXPECT_EQ(moved.at("tracks_lost").get<int>(), 1);
    EXPECT_EQ(read_json(t / "s2" / "summary.json").at("odometry_gaps").get<int>(), 0);
    const double ate = trajectory_ate(t.path(), t / "s2", b, "s2-eval");
    const double ate_moved = trajectory_ate(t.path(), t / "s2-moved", b, "s2-moved-eval");
    RecordProperty("ate_resumed", std::to_string(ate));
    RecordProperty("ate_resumed_moved", std::to_string(ate_moved));
    EXPECT_LT(ate_moved, 0.5 * ate);
}

}  // namespace
}  // namespace ratslam::tools_test
