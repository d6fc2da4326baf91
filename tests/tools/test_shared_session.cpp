// Sequential sessions (thesis section 3.3.2.4): robot B starts from robot A's
// saved map, merges when its views match A's in a consistent run, and maps on in
// the shared map. The merge must happen where the two paths really share a place,
// and an aliased world must not merge falsely.
#include <algorithm>
#include <cmath>
#include <string>

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include "tool_test_util.hpp"

namespace ratslam::tools_test {
namespace {

using ::testing::HasSubstr;

// Ground-truth position nearest in time.
std::pair<double, double> truth_at(const std::vector<Row>& truth, double t) {
    const Row* best = &truth.front();
    for (const Row& r : truth)
        if (std::fabs(r.num(0) - t) < std::fabs(best->num(0) - t)) best = &r;
    return {best->num(1), best->num(2)};
}

struct Session {
    int code = -1;
    std::string err;
    nlohmann::json summary;
    double merge_error_m = -1.0;  // true distance between the matched places (if merged)
};

// Maps robot A, then robot B from A's map; measures where the merge happened.
// `b_args`: more options for B's session; `sim_args`: for the simulator.
Session run_sequential(const TempDir& t, const std::string& scenario, int seed = 1,
                       const std::vector<std::string>& b_args = {}, const std::vector<std::string>& sim_args = {}) {
    Session s;
    const fs::path logs = t / "logs";
    std::vector<std::string> sim = {"sim", scenario, "--out", (t / "sim").string(), "--seed", std::to_string(seed)};
    sim.insert(sim.end(), sim_args.begin(), sim_args.end());
    RunResult r = run_ratslam(sim, logs);
    EXPECT_EQ(r.code, 0) << r.err;
    const fs::path a = t / "sim" / "A", b = t / "sim" / "B";
    r = run_ratslam({"replay", a.string(), "--out", (t / "mapA").string(), "--quiet", "--no-progress"}, logs);
    EXPECT_EQ(r.code, 0) << r.err;
    std::vector<std::string> b_run = {"replay", b.string(), "--shared", (t / "mapA" / "map.rsm").string(),
                                      "--robot-id", "1", "--out", (t / "mapAB").string(), "--no-progress"};
    b_run.insert(b_run.end(), b_args.begin(), b_args.end());
    r = run_ratslam(b_run, logs);
    s.code = r.code;
    s.err = r.err;
    if (r.code != 0) return s;
    s.summary = read_json(t / "mapAB" / "summary.json");
    const nlohmann::json& m = s.summary.at("merge");
    if (!m.at("merged").get<bool>()) return s;
    // A's template seq -> its first experience's creation time -> A's true
    // position then; B's true position at the merge frame.
    const unsigned seq = m.at("peer_template").at(1).get<unsigned>();
    double t_a = -1.0;
    for (const Row& e : csv_rows(t / "mapA" / "experiences.csv"))
        if (std::stoul(e.cells[7]) == seq) {
            t_a = e.num(3);
            break;
        }
    EXPECT_GE(t_a, 0.0);
    // Merged at rest, after the last frame: where B made the experience that
    // matched.
    double t_b = m.at("t").get<double>();
    if (m.at("at_rest").get<bool>()) {
        const unsigned b_seq = m.at("own_experience").at(1).get<unsigned>();
        for (const Row& e : csv_rows(t / "mapAB" / "experiences.csv"))
            if (e.cells[1] == "1" && std::stoul(e.cells[2]) == b_seq) t_b = e.num(3);
    }
    const auto pa = truth_at(csv_rows(a / "groundtruth.csv"), t_a);
    const auto pb = truth_at(csv_rows(b / "groundtruth.csv"), t_b);
    s.merge_error_m = std::hypot(pa.first - pb.first, pa.second - pb.second);
    return s;
}

// How far a link's `to` lies from where the link from `from` places it (m):
// links.csv from,to,d,heading,...; experiences.csv id,robot,seq,t,x,y,th,...
double link_residual_m(const std::vector<Row>& experiences, const Row& link) {
    const Row& from = experiences.at(std::stoul(link.cells[0]));
    const Row& to = experiences.at(std::stoul(link.cells[1]));
    const double direction = from.num(6) + link.num(3);
    return std::hypot(from.num(4) + link.num(2) * std::cos(direction) - to.num(4),
                      from.num(5) + link.num(2) * std::sin(direction) - to.num(5));
}

// Do a link's two ends belong to two robots?
bool joins_two_robots(const std::vector<Row>& experiences, const Row& link) {
    return experiences.at(std::stoul(link.cells[0])).cells[1] != experiences.at(std::stoul(link.cells[1])).cells[1];
}

// `ratslam eval` of the session's merged map (t/mapAB), each robot's
// experiences against its own ground truth.
nlohmann::json merged_map_eval(const TempDir& t) {
    const fs::path sim = t / "sim";
    return experience_eval(
        t.path(), {(t / "mapAB").string(), "--truth", (sim / "B").string(), "--truth-of", "0=" + (sim / "A").string()},
        "merged");
}

// A sequential session of `scenario` (seed 1) that must merge, and its
// figures: the merged map against the single robot of the whole route, and
// A's part of it (aligned on its own) against A's map alone; recorded as the
// test's properties. Replays the single robot into t/single. `ok` only when
// the session merged and every figure was measured.
struct SessionFigures {
    bool ok = false;
    Session session;
    double single_rmse = 0.0, merged_rmse = 0.0, a_before = 0.0, a_after = -1.0;
};

SessionFigures merged_session_figures(const TempDir& t, const std::string& scenario) {
    SessionFigures f;
    f.session = run_sequential(t, scenario);
    EXPECT_EQ(f.session.code, 0) << f.session.err;
    if (f.session.code != 0) return f;
    const bool b_merged = f.session.summary.at("merge").at("merged").get<bool>();
    EXPECT_TRUE(b_merged) << scenario << ": B did not merge into A's map";
    if (!b_merged) return f;
    const fs::path sim = t / "sim";
    const RunResult r = run_ratslam(
        {"replay", (sim / "single").string(), "--out", (t / "single").string(), "--quiet", "--no-progress"}, t / "logs");
    EXPECT_EQ(r.code, 0) << r.err;
    if (r.code != 0) return f;
    const nlohmann::json single = experience_eval(t.path(), {(t / "single").string(), "--truth", (sim / "single").string()}, "single");
    const nlohmann::json alone = experience_eval(t.path(), {(t / "mapA").string(), "--truth", (sim / "A").string()}, "alone");
    const nlohmann::json merged = merged_map_eval(t);
    f.single_rmse = map_rmse(single);
    f.merged_rmse = map_rmse(merged);
    f.a_before = map_rmse(alone);
    f.a_after = part_rmse(merged, 0);
    ::testing::Test::RecordProperty("single_rmse", std::to_string(f.single_rmse));
    ::testing::Test::RecordProperty("merged_rmse", std::to_string(f.merged_rmse));
    ::testing::Test::RecordProperty("a_part_before", std::to_string(f.a_before));
    ::testing::Test::RecordProperty("a_part_after", std::to_string(f.a_after));
    EXPECT_GE(f.a_after, 0.0) << "no part of the merged map is robot A's";
    f.ok = f.a_after >= 0.0;
    return f;
}

TEST(ToolsSharedSession, LabRobotBMergesIntoRobotAsMapWhereThePathsMeet) {
#if defined(__SANITIZE_ADDRESS__)
    GTEST_SKIP() << "accuracy runs in the optimised build (the -O0 maps are bit-identical)";
#endif
    TempDir t;
    const Session s = run_sequential(t, "lab");
    ASSERT_EQ(s.code, 0) << s.err;
    EXPECT_THAT(s.err, HasSubstr("merged into robot 0's map"));
    ASSERT_TRUE(s.summary.at("merge").at("merged").get<bool>());
    RecordProperty("merge_place_error_m", std::to_string(s.merge_error_m));
    EXPECT_LT(s.merge_error_m, 0.5) << "merged on views of different places";
    EXPECT_GE(s.summary.at("merge").at("evidence").get<int>(), 5);
    // The output map holds both robots' experiences, A's all kept.
    const auto a_rows = csv_rows(t / "mapA" / "experiences.csv");
    std::size_t from_a = 0, from_b = 0;
    for (const Row& e : csv_rows(t / "mapAB" / "experiences.csv")) (e.cells[1] == "0" ? from_a : from_b)++;
    EXPECT_EQ(from_a, a_rows.size());
    EXPECT_GT(from_b, 10u);
    // B's trajectory in the shared map is far better than its odometry.
    const fs::path json = t / "eval.json";
    const RunResult r = run_ratslam({"eval", (t / "mapAB").string(), "--truth", (t / "sim" / "B").string(), "--json",
                                     json.string()},
                                    t / "logs");
    ASSERT_EQ(r.code, 0) << r.err;
    const nlohmann::json e = read_json(json);
    EXPECT_LT(e.at("map").at("ate_se2").at("rmse").get<double>(),
              0.5 * e.at("odometry").at("ate_se2").at("rmse").get<double>());
}

TEST(ToolsSharedSession, OnLabsBendsBsMatchesAgreeWhereBSawEachView) {
#if defined(__SANITIZE_ADDRESS__)
    GTEST_SKIP() << "accuracy runs in the optimised build (the -O0 maps are bit-identical)";
#endif
    // On seeds 2 and 4 B's templates of the bends were learned a few frames
    // before the views that matched A's; judged by those templates'
    // experiences, 10 and 12 of B's matches disagreed with the run before it
    // merged (at frames 183 and 191). Judged by where B saw each view, one.
    for (int seed : {2, 4}) {
        TempDir t;
        const Session s = run_sequential(t, "lab", seed);
        ASSERT_EQ(s.code, 0) << s.err;
        const nlohmann::json& m = s.summary.at("merge");
        ASSERT_TRUE(m.at("merged").get<bool>()) << "seed " << seed;
        RecordProperty("merge_frame_seed" + std::to_string(seed), std::to_string(m.at("frame").get<int>()));
        EXPECT_LE(m.at("rejected_matches").get<int>(), 2) << "seed " << seed;
        EXPECT_LT(m.at("frame").get<int>(), 170) << "seed " << seed;
        EXPECT_LT(s.merge_error_m, 0.5) << "seed " << seed << " merged on views of different places";
    }
}

// Lab seed 2: before the merge B's map already met A's places a second time,
// off the merge's transform by both robots' drift. Those matches agree among
// themselves, so the merge joins them too (closing joins, as the offline
// merge does): the map 0.106 m without them, 0.090 m with. Every join
// between the robots' experiences is of one place on the ground truth.
TEST(ToolsSharedSession, WhereBsMapMetAsAgainOffTheMergesTransformTheMergeClosesThatLoopToo) {
#if defined(__SANITIZE_ADDRESS__)
    GTEST_SKIP() << "accuracy runs in the optimised build (the -O0 maps are bit-identical)";
#endif
    TempDir t;
    const Session s = run_sequential(t, "lab", 2);
    ASSERT_EQ(s.code, 0) << s.err;
    const nlohmann::json& m = s.summary.at("merge");
    ASSERT_TRUE(m.at("merged").get<bool>());
    EXPECT_GE(m.at("closing_joins").get<int>(), 5);
    EXPECT_GT(m.at("joins").get<int>(), m.at("closing_joins").get<int>());
    const std::vector<Row> truth[2] = {csv_rows(t / "sim" / "A" / "groundtruth.csv"),
                                       csv_rows(t / "sim" / "B" / "groundtruth.csv")};
    const std::vector<Row> experiences = csv_rows(t / "mapAB" / "experiences.csv");
    int joins = 0;
    for (const Row& l : csv_rows(t / "mapAB" / "links.csv")) {
        const Row& from = experiences.at(std::stoul(l.cells[0]));
        const Row& to = experiences.at(std::stoul(l.cells[1]));
        if (from.cells[1] == to.cells[1] || l.num(5) != 0.0) continue;  // a join takes no time
        ++joins;
        const auto pf = truth_at(truth[std::stoi(from.cells[1])], from.num(3));
        const auto pt = truth_at(truth[std::stoi(to.cells[1])], to.num(3));
        EXPECT_LT(std::hypot(pf.first - pt.first, pf.second - pt.second), 0.5)
            << "the join of experiences " << l.cells[0] << " and " << l.cells[1];
    }
    // The merge's joins, and those found after it that were made where B
    // stood at its experience.
    EXPECT_GE(joins, m.at("joins").get<int>());
    EXPECT_LE(joins, m.at("joins").get<int>() + m.at("meetings").at("joins").get<int>());
}

TEST(ToolsSharedSession, WhereBMeetsAsPlacesAgainAfterTheMergeThatLoopIsClosedToo) {
#if defined(__SANITIZE_ADDRESS__)
    GTEST_SKIP() << "accuracy runs in the optimised build (the -O0 maps are bit-identical)";
#endif
    // roads seed 11: B merges on its first meeting with A's map, then drives
    // on to where A's first road lies 3 m and more off B's drifted map: a run
    // of B's views that match A's templates there, agreeing among themselves
    // off the merge's transform, joins the maps again (MapMeetings).
    // Measured: the map 0.065 m with those joins, 0.815 m without.
    TempDir t;
    const Session s = run_sequential(t, "roads", 11);
    ASSERT_EQ(s.code, 0) << s.err;
    const nlohmann::json& m = s.summary.at("merge");
    ASSERT_TRUE(m.at("merged").get<bool>());
    EXPECT_GE(m.at("meetings").at("closures").get<int>(), 1);
    EXPECT_GE(m.at("meetings").at("closing_joins").get<int>(), 5);
    EXPECT_LT(map_rmse(merged_map_eval(t)), 0.3);
}

TEST(ToolsSharedSession, LabMergedMapBeatsTheSingleRobotAndBCorrectsAsPart) {
#if defined(__SANITIZE_ADDRESS__)
    GTEST_SKIP() << "accuracy runs in the optimised build (the -O0 maps are bit-identical)";
#endif
    // Under OpenRatSLAM's experience rule (exp_stay_on_same_view = 0) B made
    // a second experience of one of A's views 0.5 m past A's place and later
    // closed onto it 0.79 m off: A's part 0.086 m alone -> 0.174 m merged.
    // Relaxed only (exp_solve_at_rest = 0), A's part came out 0.060 m against
    // 0.055 m alone; solved at rest, where a join weighs less than a robot's
    // own odometry, 0.054 m against 0.056 m (the merged map 0.073 m, the
    // single robot 0.079 m).
    TempDir t;
    const SessionFigures f = merged_session_figures(t, "lab");
    ASSERT_TRUE(f.ok);
    EXPECT_LE(f.merged_rmse, f.single_rmse) << "merged " << f.merged_rmse << " m, single robot " << f.single_rmse << " m";
    EXPECT_LT(f.a_after, f.a_before) << "A's part " << f.a_before << " m alone, " << f.a_after << " m merged";
}

TEST(ToolsSharedSession, CircleMergedMapIsWithinTenPercentOfTheSingleRobotAndBCorrectsA) {
#if defined(__SANITIZE_ADDRESS__)
    GTEST_SKIP() << "accuracy runs in the optimised build (the -O0 maps are bit-identical)";
#endif
    TempDir t;
    const SessionFigures f = merged_session_figures(t, "circle");
    ASSERT_TRUE(f.ok);
    EXPECT_LT(f.session.merge_error_m, 1.0);
    EXPECT_LE(f.merged_rmse, 1.1 * f.single_rmse) << "merged " << f.merged_rmse << " m, single robot " << f.single_rmse << " m";
    // Robot A's part, aligned on its own: closer to the truth once B's
    // experiences joined it than in A's map alone.
    EXPECT_LT(f.a_after, 0.8 * f.a_before) << "A's part " << f.a_before << " m before, " << f.a_after << " m after";
}

TEST(ToolsSharedSession, RoadsFiveRobotsMergeInTurnWithinTenPercentOfTheSingleRobot) {
#if defined(__SANITIZE_ADDRESS__)
    GTEST_SKIP() << "accuracy runs in the optimised build (the -O0 maps are bit-identical)";
#endif
    // Thesis fig. 15: five robots map a road network in turn, each starting
    // from its predecessor's shared map. The roads' strict match threshold
    // makes matches sparse, so a run of 3 consistent matches is the evidence.
    TempDir t;
    const fs::path logs = t / "logs", sim = t / "sim";
    RunResult r = run_ratslam({"sim", "roads", "--out", sim.string(), "--seed", "1"}, logs);
    ASSERT_EQ(r.code, 0) << r.err;
    r = run_ratslam({"replay", (sim / "A").string(), "--out", (t / "A").string(), "--quiet", "--no-progress"}, logs);
    ASSERT_EQ(r.code, 0) << r.err;
    const std::vector<std::string> robots = {"A", "B", "C", "D", "E"};
    std::vector<std::string> truths;
    for (std::size_t i = 1; i < robots.size(); ++i) {
        r = run_ratslam({"replay", (sim / robots[i]).string(), "--shared", (t / robots[i - 1] / "map.rsm").string(),
                         "--robot-id", std::to_string(i), "--merge-matches", "3", "--out", (t / robots[i]).string(),
                         "--quiet", "--no-progress"},
                        logs);
        ASSERT_EQ(r.code, 0) << r.err;
        EXPECT_TRUE(read_json(t / robots[i] / "summary.json").at("merge").at("merged").get<bool>()) << robots[i];
        truths.insert(truths.end(), {"--truth-of", std::to_string(i - 1) + "=" + (sim / robots[i - 1]).string()});
    }
    r = run_ratslam({"replay", (sim / "single").string(), "--out", (t / "single").string(), "--quiet", "--no-progress"},
                    logs);
    ASSERT_EQ(r.code, 0) << r.err;
    truths.insert(truths.begin(), {(t / "E").string(), "--truth", (sim / "E").string()});
    const nlohmann::json merged = experience_eval(t.path(), truths, "merged");
    const nlohmann::json single = experience_eval(t.path(), {(t / "single").string(), "--truth", (sim / "single").string()}, "single");
    const nlohmann::json alone = experience_eval(t.path(), {(t / "A").string(), "--truth", (sim / "A").string()}, "alone");
    EXPECT_EQ(merged.at("robots").size(), 5u);
    const double merged_rmse = map_rmse(merged);
    const double single_rmse = map_rmse(single);
    RecordProperty("merged_rmse", std::to_string(merged_rmse));
    RecordProperty("single_rmse", std::to_string(single_rmse));
    EXPECT_LE(merged_rmse, 1.1 * single_rmse) << "merged " << merged_rmse << " m, single robot " << single_rmse << " m";
    // The later robots' experiences correct A's part of the map.
    EXPECT_LT(part_rmse(merged, 0), 0.8 * map_rmse(alone));
}

// lab's sequential session of `seed` with its tuning row (in `row`) and with
// `set` (KEY=VALUE) over it (in `over`): both merged maps' RMSE, -1 for a
// session that failed or did not merge.
struct TuningRowFigures {
    double with_row = -1.0, with_set = -1.0;
};
TuningRowFigures lab_tuning_row_against(const TempDir& row, const TempDir& over, int seed, const std::string& set) {
    TuningRowFigures f;
    const auto merged_rmse = [](const TempDir& t, const Session& s) {
        EXPECT_EQ(s.code, 0) << s.err;
        const bool merged = s.code == 0 && s.summary.at("merge").at("merged").get<bool>();
        EXPECT_TRUE(merged) << t.path();
        return merged ? map_rmse(merged_map_eval(t)) : -1.0;
    };
    f.with_row = merged_rmse(row, run_sequential(row, "lab", seed));
    f.with_set = merged_rmse(over, run_sequential(over, "lab", seed, {"--set", set}));
    ::testing::Test::RecordProperty("merged_rmse", std::to_string(f.with_row));
    ::testing::Test::RecordProperty("merged_rmse_with_" + set, std::to_string(f.with_set));
    return f;
}

// lab's joins are off by 0.12 to 0.15 m against the ground truth (a forward
// camera sees a view from well short of its place), twice circle's and roads':
// its tuning row relaxes them at exp_peer_correction 0.15 instead of 0.25.
// Relaxed only, seed 15's sequential session measured +24% on the single
// robot at 0.25 and +1% at 0.15. Solved at rest (exp_solve_at_rest), the
// final map is the least-squares one whatever rate relaxed it on the way
// (the rate still shapes the map while the robot drives): the two agree to a
// micrometre, within 10% of the single robot.
TEST(ToolsSharedSession, LabsSolvedMapDoesNotDependOnTheRateItsJoinsWereRelaxedAt) {
#if defined(__SANITIZE_ADDRESS__)
    GTEST_SKIP() << "accuracy runs in the optimised build (the -O0 maps are bit-identical)";
#endif
    TempDir t, at_default;
    const TuningRowFigures f = lab_tuning_row_against(t, at_default, 15, "exp_peer_correction=0.25");
    ASSERT_GT(f.with_row, 0.0);
    ASSERT_GT(f.with_set, 0.0);
    const fs::path sim = t / "sim";
    const RunResult r = run_ratslam(
        {"replay", (sim / "single").string(), "--out", (t / "single").string(), "--quiet", "--no-progress"}, t / "logs");
    ASSERT_EQ(r.code, 0) << r.err;
    const double single = map_rmse(experience_eval(t.path(), {(t / "single").string(), "--truth", (sim / "single").string()}, "single"));
    RecordProperty("single_rmse", std::to_string(single));
    EXPECT_LE(f.with_row, 1.1 * single) << "merged " << f.with_row << " m, single robot " << single << " m";
    EXPECT_NEAR(f.with_set, f.with_row, 1e-6) << "at 0.25 " << f.with_set << " m, at 0.15 " << f.with_row << " m";
    // Relaxed only, the rate decides again: 0.15 and 0.25 give two maps.
    TempDir relaxed_row, relaxed_default;
    const Session at_row = run_sequential(relaxed_row, "lab", 15, {"--set", "exp_solve_at_rest=0"});
    const Session at_025 = run_sequential(relaxed_default, "lab", 15,
                                          {"--set", "exp_solve_at_rest=0", "--set", "exp_peer_correction=0.25"});
    ASSERT_EQ(at_row.code, 0) << at_row.err;
    ASSERT_EQ(at_025.code, 0) << at_025.err;
    const double relaxed_at_row = map_rmse(merged_map_eval(relaxed_row));
    const double relaxed_at_025 = map_rmse(merged_map_eval(relaxed_default));
    EXPECT_GT(std::abs(relaxed_at_025 - relaxed_at_row), 1e-3)
        << "relaxed only: at 0.25 " << relaxed_at_025 << " m, at 0.15 " << relaxed_at_row << " m";
}

// lab's tuning row faces its joins back by the turn between the two robots'
// views (exp_join_view_turn). Seed 4's sequential session: measured 0.061 m
// with it, 0.080 m facing 0 (-24%; the single robot 0.085 m) relaxed only;
// solved at rest 0.059 m against 0.068 m (-13%).
TEST(ToolsSharedSession, LabsJoinsFacingBackByTheTurnBetweenTheViewsMakeSeed4Truer) {
#if defined(__SANITIZE_ADDRESS__)
    GTEST_SKIP() << "accuracy runs in the optimised build (the -O0 maps are bit-identical)";
#endif
    TempDir t, facing_zero;
    const TuningRowFigures f = lab_tuning_row_against(t, facing_zero, 4, "exp_join_view_turn=0");
    ASSERT_GT(f.with_row, 0.0);
    ASSERT_GT(f.with_set, 0.0);
    EXPECT_LT(f.with_row, 0.9 * f.with_set) << "facing back " << f.with_row << " m, facing 0 " << f.with_set << " m";
}

// roads seed 24: B's last frames meet A's place again, and that meeting is
// still waiting for a better frame when the recording ends (MapMeetings::
// finish joins it on its best one, the map's last link). No frame follows to
// relax the join, so the session relaxes it before writing the map: measured,
// its two ends lie 0.019 m off the join's vector, 0.061 m unrelaxed.
TEST(ToolsSharedSession, AJoinMadeAfterTheLastFrameIsRelaxedBeforeTheMapIsWritten) {
#if defined(__SANITIZE_ADDRESS__)
    GTEST_SKIP() << "accuracy runs in the optimised build (the -O0 maps are bit-identical)";
#endif
    TempDir t;
    const Session s = run_sequential(t, "roads", 24);
    ASSERT_EQ(s.code, 0) << s.err;
    ASSERT_TRUE(s.summary.at("merge").at("merged").get<bool>());
    const std::vector<Row> experiences = csv_rows(t / "mapAB" / "experiences.csv");
    const std::vector<Row> links = csv_rows(t / "mapAB" / "links.csv");
    ASSERT_FALSE(links.empty());
    const Row& join = links.back();
    ASSERT_TRUE(joins_two_robots(experiences, join)) << "the last link joins no two robots' experiences";
    const double off = link_residual_m(experiences, join);
    RecordProperty("last_join_residual_m", std::to_string(off));
    EXPECT_LT(off, 0.035) << "the join made after the last frame was not relaxed";
}

// Another robot's camera and light raise the error of its views of the very
// place: on `roads` seed 2 B's views of A's streets match A's templates at
// 0.043 and more, above the iRat's vt_match_threshold of 0.03, so B never
// merged. The scenario's vt_peer_match_threshold (0.05) merges it, where the
// paths really meet.
TEST(ToolsSharedSession, RoadsRobotsUnderOtherLightsMergeWithinThePeerMatchThresholdOnly) {
    TempDir with, without;
    const Session s = run_sequential(with, "roads", 2);
    ASSERT_EQ(s.code, 0) << s.err;
    ASSERT_TRUE(s.summary.at("merge").at("merged").get<bool>());
    RecordProperty("merge_place_error_m", std::to_string(s.merge_error_m));
    EXPECT_LT(s.merge_error_m, 0.5);
    const Session off = run_sequential(without, "roads", 2, {"--set", "vt_peer_match_threshold=0"});
    ASSERT_EQ(off.code, 0) << off.err;
    EXPECT_FALSE(off.summary.at("merge").at("merged").get<bool>());
}

// The figures of a merge step by step (the thesis's figures 20 to 27, (b) and (c)):
// the session keeps its two maps as they were at the merge. They are what the merge
// was: B's own map then, and A's with all of it merged in, B's joined experience
// placed exactly on A's matched one.
TEST(ToolsSharedSession, KeepsBothMapsAsTheyWereAtTheMergeForItsFigures) {
    TempDir t;
    const Session s = run_sequential(t, "lab");
    ASSERT_EQ(s.code, 0) << s.err;
    const nlohmann::json& m = s.summary.at("merge");
    ASSERT_TRUE(m.at("merged").get<bool>());
    const fs::path own = t / "mapAB" / "merge-own.rsm", shared = t / "mapAB" / "merge-shared.rsm";
    ASSERT_TRUE(fs::exists(own));
    ASSERT_TRUE(fs::exists(shared));
    const fs::path logs = t / "logs";
    auto counts = [&](const fs::path& map) {
        const fs::path json = t / (map.stem().string() + ".json");
        const RunResult r = run_ratslam({"eval", map.string(), "--truth", (t / "sim" / "B").string(), "--json",
                                         json.string()},
                                        logs);
        EXPECT_EQ(r.code, 0) << r.err;
        return read_json(json).at("counts");
    };
    // B's experiences made up to the merge; all of A's.
    const double t_merge = m.at("t").get<double>();
    std::size_t b_before = 0;
    for (const Row& e : csv_rows(t / "mapAB" / "experiences.csv"))
        if (e.cells[1] == "1" && e.num(3) <= t_merge) ++b_before;
    const std::size_t a_all = csv_rows(t / "mapA" / "experiences.csv").size();
    ASSERT_GT(b_before, 5u);
    const nlohmann::json own_counts = counts(own), shared_counts = counts(shared);
    EXPECT_EQ(own_counts.at("experiences").get<std::size_t>(), b_before);
    EXPECT_EQ(own_counts.at("robots").get<int>(), 1);
    EXPECT_EQ(shared_counts.at("experiences").get<std::size_t>(), a_all + b_before);
    EXPECT_EQ(shared_counts.at("robots").get<int>(), 2);

    // The join: marked by either experience, the shared map shows one place.
    auto name = [](const nlohmann::json& id) {
        return std::to_string(id.at(0).get<int>()) + ":" + std::to_string(id.at(1).get<int>());
    };
    const std::string b_joined = name(m.at("own_experience")), a_joined = name(m.at("peer_experience"));
    EXPECT_EQ(b_joined.rfind("1:", 0), 0u);
    EXPECT_EQ(a_joined.rfind("0:", 0), 0u);
    const fs::path by_b = t / "b.svg", by_a = t / "a.svg";
    RunResult r = run_ratslam({"plot", shared.string(), "--mark", b_joined, "-o", by_b.string()}, logs);
    ASSERT_EQ(r.code, 0) << r.err;
    r = run_ratslam({"plot", shared.string(), "--mark", a_joined, "-o", by_a.string()}, logs);
    ASSERT_EQ(r.code, 0) << r.err;
    EXPECT_EQ(read_text(by_a), read_text(by_b)) << "B's joined experience is not on A's";
    EXPECT_EQ(run_ratslam({"plot", own.string(), "--mark", b_joined, "-o", by_b.string()}, logs).code, 0);
    EXPECT_EQ(run_ratslam({"plot", own.string(), "--mark", a_joined, "-o", by_b.string()}, logs).code, 1);
    // In the pose cells too, from the directory's map file.
    r = run_ratslam({"plot", (t / "mapAB").string(), "--pose-cells", "--mark", b_joined, "--mark", a_joined, "-o",
                     by_b.string()},
                    logs);
    ASSERT_EQ(r.code, 0) << r.err;
    EXPECT_THAT(read_text(by_b), HasSubstr(">x (cells)<"));
    r = run_ratslam({"plot", (t / "mapAB").string(), "--pose-cells-3d", "--mark", b_joined, "-o", by_b.string()},
                    logs);
    ASSERT_EQ(r.code, 0) << r.err;
    EXPECT_THAT(read_text(by_b), HasSubstr(">heading (deg)<"));

    // A run that does not merge leaves none of them behind from an earlier one.
    r = run_ratslam({"replay", (t / "sim" / "B").string(), "--robot-id", "1", "--out", (t / "mapAB").string(),
                     "--quiet", "--no-progress"},
                    logs);
    ASSERT_EQ(r.code, 0) << r.err;
    EXPECT_FALSE(fs::exists(own));
    EXPECT_FALSE(fs::exists(shared));
}

// lab seed 11 with each robot its own wheels: B's live views never make a run
// that stands on A's map. At rest after its last frame B looks back through
// the two maps, as `ratslam merge` does, and merges there, on the place both
// saw; with --no-look-back the map stays its own.
TEST(ToolsSharedSession, UnmergedByItsLastFrameBLooksBackAtRestAndMergesWhereBothWere) {
#if defined(__SANITIZE_ADDRESS__)
    GTEST_SKIP() << "accuracy runs in the optimised build (the -O0 maps are bit-identical)";
#endif
    TempDir with, without;
    const std::vector<std::string> own_wheels = {"--wheels", "own"};
    const Session off = run_sequential(without, "lab", 11, {"--no-look-back"}, own_wheels);
    ASSERT_EQ(off.code, 0) << off.err;
    EXPECT_FALSE(off.summary.at("merge").at("merged").get<bool>());
    const Session s = run_sequential(with, "lab", 11, {}, own_wheels);
    ASSERT_EQ(s.code, 0) << s.err;
    const nlohmann::json& m = s.summary.at("merge");
    ASSERT_TRUE(m.at("merged").get<bool>());
    EXPECT_TRUE(m.at("at_rest").get<bool>());
    EXPECT_EQ(m.at("frame").get<std::size_t>(), s.summary.at("frames").get<std::size_t>() - 1);
    EXPECT_THAT(s.err, HasSubstr("merged into robot 0's map at rest after its last frame"));
    EXPECT_GE(m.at("evidence").get<int>(), 5);
    RecordProperty("merge_place_error_m", std::to_string(s.merge_error_m));
    EXPECT_GE(s.merge_error_m, 0.0);
    EXPECT_LT(s.merge_error_m, 0.5) << "merged on views of different places";
    // One map of both robots, every experience of A's kept.
    std::size_t from_a = 0, from_b = 0;
    for (const Row& e : csv_rows(with / "mapAB" / "experiences.csv")) (e.cells[1] == "0" ? from_a : from_b)++;
    EXPECT_EQ(from_a, csv_rows(with / "mapA" / "experiences.csv").size());
    EXPECT_EQ(from_b, csv_rows(without / "mapAB" / "experiences.csv").size());
    // Unsolved at rest (exp_solve_at_rest 0), the joins are relaxed as the
    // frame after a merge would have: measured, their ends lie 0.021 m off the
    // joins' vectors (median), 0.051 m unrelaxed.
    TempDir unsolved;
    const Session u = run_sequential(unsolved, "lab", 11, {"--set", "exp_solve_at_rest=0"}, own_wheels);
    ASSERT_EQ(u.code, 0) << u.err;
    ASSERT_TRUE(u.summary.at("merge").at("at_rest").get<bool>());
    const std::vector<Row> experiences = csv_rows(unsolved / "mapAB" / "experiences.csv");
    std::vector<double> residuals;
    for (const Row& link : csv_rows(unsolved / "mapAB" / "links.csv"))
        if (joins_two_robots(experiences, link)) residuals.push_back(link_residual_m(experiences, link));
    ASSERT_GE(residuals.size(), 5u);
    std::sort(residuals.begin(), residuals.end());
    RecordProperty("join_residual_median_m", std::to_string(residuals[residuals.size() / 2]));
    EXPECT_LT(residuals[residuals.size() / 2], 0.035) << "the joins made at rest were not relaxed";
    // A live merge is not marked at rest.
    TempDir live;
    const Session l = run_sequential(live, "lab");
    ASSERT_EQ(l.code, 0) << l.err;
    ASSERT_TRUE(l.summary.at("merge").at("merged").get<bool>());
    EXPECT_FALSE(l.summary.at("merge").at("at_rest").get<bool>());
}

TEST(ToolsSharedSession, AliasedWorldDoesNotMergeFalsely) {
#if defined(__SANITIZE_ADDRESS__)
    GTEST_SKIP() << "accuracy runs in the optimised build (the -O0 maps are bit-identical)";
#endif
    TempDir t;
    const Session s = run_sequential(t, "aliased");
    ASSERT_EQ(s.code, 0) << s.err;
    const nlohmann::json& m = s.summary.at("merge");
    RecordProperty("merged", m.at("merged").get<bool>() ? "yes" : "no");
    RecordProperty("rejected_matches", std::to_string(m.at("rejected_matches").get<unsigned>()));
    if (m.at("merged").get<bool>()) {
        RecordProperty("merge_place_error_m", std::to_string(s.merge_error_m));
        EXPECT_LT(s.merge_error_m, 1.0) << "a false merge";
    }
}

TEST(ToolsSharedSession, RefusesTheSameRobotIdAndCombiningWithResume) {
    TempDir t;
    const fs::path logs = t / "logs";
    const fs::path a = simulate_loop(t / "sim", 1);
    ASSERT_FALSE(a.empty());
    RunResult r = run_ratslam({"replay", a.string(), "--out", (t / "m").string(), "--quiet", "--no-progress"}, logs);
    ASSERT_EQ(r.code, 0) << r.err;
    const std::string map = (t / "m" / "map.rsm").string();
    r = run_ratslam({"replay", a.string(), "--shared", map, "--out", (t / "o").string()}, logs);
    EXPECT_EQ(r.code, 1);
    EXPECT_THAT(r.err, HasSubstr("--robot-id"));
    EXPECT_FALSE(fs::exists(t / "o"));
    r = run_ratslam({"replay", a.string(), "--shared", map, "--resume", map, "--robot-id", "1"}, logs);
    EXPECT_EQ(r.code, 2);
    r = run_ratslam({"replay", a.string(), "--shared", map, "--robot-id", "1", "--merge-matches", "0"}, logs);
    EXPECT_EQ(r.code, 2);
    r = run_ratslam({"replay", a.string(), "--no-look-back", "--robot-id", "1"}, logs);
    EXPECT_EQ(r.code, 2);
    EXPECT_THAT(r.err, HasSubstr("--no-look-back goes with --shared"));
    // A robot whose pose cells are another size cannot map on from this map.
    r = run_ratslam({"replay", a.string(), "--shared", map, "--robot-id", "1", "--set", "pc_cell_x_size=0.6", "--out",
                     (t / "o").string()},
                    logs);
    EXPECT_EQ(r.code, 1);
    EXPECT_THAT(r.err, HasSubstr(map + ": map file was made with pc_cell_x_size = 0.5, the configuration has 0.6"));
    EXPECT_FALSE(fs::exists(t / "o"));
}

}  // namespace
}  // namespace ratslam::tools_test
