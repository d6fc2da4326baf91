// `ratslam merge A.map B.map`: the offline brain-to-brain merge finds the place
// two robots' maps share by itself, merges there and nowhere else.
#include <cmath>
#include <string>

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include "tool_test_util.hpp"

namespace ratslam::tools_test {
namespace {

using ::testing::HasSubstr;

struct TwoMaps {
    fs::path sim, a, b;
};

// Simulates a scenario and maps its robots A (id 0) and B (id 1) apart.
TwoMaps map_apart(const TempDir& t, const std::string& scenario, int seed = 1) {
    const fs::path logs = t / "logs";
    TwoMaps m{t / "sim", t / "A", t / "B"};
    RunResult r = run_ratslam({"sim", scenario, "--out", m.sim.string(), "--seed", std::to_string(seed)}, logs);
    EXPECT_EQ(r.code, 0) << r.err;
    r = run_ratslam({"replay", (m.sim / "A").string(), "--out", m.a.string(), "--quiet", "--no-progress"}, logs);
    EXPECT_EQ(r.code, 0) << r.err;
    r = run_ratslam({"replay", (m.sim / "B").string(), "--out", m.b.string(), "--robot-id", "1", "--quiet",
                     "--no-progress"},
                    logs);
    EXPECT_EQ(r.code, 0) << r.err;
    return m;
}

// True distance between the two matched places of a merge report.
double merge_place_error(const TwoMaps& m, const nlohmann::json& j, const std::string& base, const std::string& other) {
    const auto pa = truth_position(m.sim / base, j.at("base_t").get<double>());
    const auto pb = truth_position(m.sim / other, j.at("other_t").get<double>());
    return std::hypot(pa.first - pb.first, pa.second - pb.second);
}

// `ratslam merge A B -o T/AB.map --out-dir T/AB --json T/ab.json EXTRA...`.
RunResult merge_a_and_b(const TempDir& t, const TwoMaps& m, const std::vector<std::string>& extra = {}) {
    std::vector<std::string> args{"merge", (m.a / "map.rsm").string(), (m.b / "map.rsm").string(), "-o",
                                  (t / "AB.map").string(), "--out-dir", (t / "AB").string(), "--json",
                                  (t / "ab.json").string()};
    args.insert(args.end(), extra.begin(), extra.end());
    return run_ratslam(args, t / "logs");
}

// The merged map left in T/AB by `--out-dir`, each robot against its own
// ground truth.
nlohmann::json merged_map_eval(const TempDir& t, const TwoMaps& m) {
    return experience_eval(
        t.path(), {(t / "AB").string(), "--truth", (m.sim / "A").string(), "--truth-of", "1=" + (m.sim / "B").string()},
        "merged");
}

// The figures of an offline merge left in T/AB by `--out-dir`: the merged
// map (each robot against its own ground truth), the single robot's map of
// the whole route, and A's and B's maps alone.
struct OfflineFigures {
    nlohmann::json merged, single, a_alone, b_alone;
};

OfflineFigures offline_figures(const TempDir& t, const TwoMaps& m) {
    const RunResult r = run_ratslam(
        {"replay", (m.sim / "single").string(), "--out", (t / "S").string(), "--quiet", "--no-progress"}, t / "logs");
    EXPECT_EQ(r.code, 0) << r.err;
    OfflineFigures f;
    f.merged = merged_map_eval(t, m);
    f.single = experience_eval(t.path(), {(t / "S").string(), "--truth", (m.sim / "single").string()}, "single");
    f.a_alone = experience_eval(t.path(), {m.a.string(), "--truth", (m.sim / "A").string()}, "a_alone");
    f.b_alone = experience_eval(t.path(), {m.b.string(), "--truth", (m.sim / "B").string()}, "b_alone");
    ::testing::Test::RecordProperty("merged_map_rmse", std::to_string(map_rmse(f.merged)));
    ::testing::Test::RecordProperty("single_map_rmse", std::to_string(map_rmse(f.single)));
    return f;
}

TEST(ToolsMerge, LabMapsMergeWhereThePathsMeetAndTheMapBeatsTheSingleRobot) {
#if defined(__SANITIZE_ADDRESS__)
    GTEST_SKIP() << "accuracy runs in the optimised build (the -O0 maps are bit-identical)";
#endif
    TempDir t;
    const TwoMaps m = map_apart(t, "lab");
    const RunResult r = merge_a_and_b(t, m);
    ASSERT_EQ(r.code, 0) << r.err;
    EXPECT_THAT(r.out, HasSubstr("merged robot 1's map into robot 0's"));
    const nlohmann::json j = read_json(t / "ab.json");
    ASSERT_TRUE(j.at("merged").get<bool>());
    EXPECT_GE(j.at("evidence").get<int>(), 5);
    const double err = merge_place_error(m, j, "A", "B");
    RecordProperty("merge_place_error_m", std::to_string(err));
    EXPECT_LT(err, 1.0) << "the merge is not at a place both robots saw";
    // The templates are united; only the matched one is not added again.
    const nlohmann::json sa = read_json(m.a / "summary.json"), sb = read_json(m.b / "summary.json");
    EXPECT_EQ(j.at("templates").get<unsigned>(),
              sa.at("templates").get<unsigned>() + sb.at("templates").get<unsigned>() - 1);
    EXPECT_EQ(j.at("experiences").get<unsigned>(),
              sa.at("experiences").get<unsigned>() + sb.at("experiences").get<unsigned>());
    EXPECT_EQ(read_text(t / "AB.map"), read_text(t / "AB" / "map.rsm"));

    // The merged map, each robot's experiences against its own ground truth,
    // is no worse than 10% above the single robot's map of the whole route.
    const OfflineFigures f = offline_figures(t, m);
    EXPECT_EQ(f.merged.at("matched").get<unsigned>(), j.at("experiences").get<unsigned>());
    EXPECT_LT(map_rmse(f.merged), 1.1 * map_rmse(f.single))
        << "merged " << map_rmse(f.merged) << " m, single robot " << map_rmse(f.single) << " m";
}

// An offline merge joins every place both robots saw, so the overlap is two
// parallel chains of links; relaxed with their corrections shared, one
// robot's drift does not bend the other's part (circle: A turns ~0.6 degrees
// a step too much and only B closes the loop). Each link at its own rate
// this map was 0.074 m against the single robot's 0.056 m, B's part 0.075 m
// against 0.061 m alone. B closes its own loop: its part keeps its shape
// (measured 0.0761 m alone and merged; before exp_settle_frames was on by
// default, 0.061 -> 0.058 m).
TEST(ToolsMerge, CircleMergedMapIsWithinTenPercentOfTheSingleRobotCorrectsAsPartAndKeepsBs) {
#if defined(__SANITIZE_ADDRESS__)
    GTEST_SKIP() << "accuracy runs in the optimised build (the -O0 maps are bit-identical)";
#endif
    TempDir t;
    const TwoMaps m = map_apart(t, "circle");
    const RunResult r = merge_a_and_b(t, m, {"--quiet"});
    ASSERT_EQ(r.code, 0) << r.err;
    const double err = merge_place_error(m, read_json(t / "ab.json"), "A", "B");
    RecordProperty("merge_place_error_m", std::to_string(err));
    EXPECT_LT(err, 1.0) << "the merge is not at a place both robots saw";
    const OfflineFigures f = offline_figures(t, m);
    EXPECT_LT(map_rmse(f.merged), 1.1 * map_rmse(f.single))
        << "merged " << map_rmse(f.merged) << " m, single robot " << map_rmse(f.single) << " m";
    EXPECT_LT(part_rmse(f.merged, 0), 0.8 * map_rmse(f.a_alone))
        << "A's part: " << map_rmse(f.a_alone) << " m alone, " << part_rmse(f.merged, 0) << " m merged";
    EXPECT_LT(part_rmse(f.merged, 1), 1.05 * map_rmse(f.b_alone))
        << "B's part: " << map_rmse(f.b_alone) << " m alone, " << part_rmse(f.merged, 1) << " m merged";
}

// circle seed 5: B's templates along A's arc match A's in order, but a peer's
// views are seen under another light and at the robot's own threshold (0.06)
// the matches break off every 3 or 4 templates (0.060 to 0.064 between): no
// run of 5. Within the scenario's vt_peer_match_threshold (0.066) they are one
// run, and the merge is made where both robots were.
TEST(ToolsMerge, CircleMapsUnderTheirOwnLightsMergeWithinThePeerMatchThresholdOnly) {
#if defined(__SANITIZE_ADDRESS__)
    GTEST_SKIP() << "accuracy runs in the optimised build (the -O0 maps are bit-identical)";
#endif
    TempDir t;
    const TwoMaps m = map_apart(t, "circle", 5);
    RunResult r = merge_a_and_b(t, m, {"--quiet", "--set", "vt_peer_match_threshold=0"});
    EXPECT_EQ(r.code, 3) << r.err;  // no shared place
    EXPECT_THAT(r.err, HasSubstr("no shared place"));
    EXPECT_FALSE(fs::exists(t / "AB.map"));
    r = merge_a_and_b(t, m, {"--quiet"});
    ASSERT_EQ(r.code, 0) << r.err;
    const nlohmann::json j = read_json(t / "ab.json");
    ASSERT_TRUE(j.at("merged").get<bool>());
    const double err = merge_place_error(m, j, "A", "B");
    RecordProperty("merge_place_error_m", std::to_string(err));
    EXPECT_LT(err, 0.5) << "the merge is not at a place both robots saw";
}

// Roads: B starts on A's last two roads (the merge) and ends on A's first,
// where both maps have drifted: the matches there disagree with the merge's
// transform (3.6 m, 51 degrees on seed 1) but agree among themselves, and
// joined as a closure they correct A's part. Without it A's part was 0.341 m
// merged against 0.337 m alone, and the map 0.862 m.
TEST(ToolsMerge, RoadsMapsMeetAgainAfterDriftingAndTheClosureCorrectsBothParts) {
#if defined(__SANITIZE_ADDRESS__)
    GTEST_SKIP() << "accuracy runs in the optimised build (the -O0 maps are bit-identical)";
#endif
    TempDir t;
    const TwoMaps m = map_apart(t, "roads");
    const RunResult r = merge_a_and_b(t, m, {"--merge-matches", "3"});
    ASSERT_EQ(r.code, 0) << r.err;
    EXPECT_THAT(r.out, HasSubstr("closed a loop"));
    const nlohmann::json j = read_json(t / "ab.json");
    EXPECT_LT(merge_place_error(m, j, "A", "B"), 1.0);
    ASSERT_GE(j.at("closures").size(), 1u);
    for (const nlohmann::json& c : j.at("closures")) {
        const double err = merge_place_error(m, c, "A", "B");  // a closure has base_t and other_t too
        RecordProperty("closure_place_error_m", std::to_string(err));
        EXPECT_LT(err, 1.0) << "a closure at places the robots did not share: " << c;
        EXPECT_GE(c.at("joins").get<int>(), 3);
    }
    const OfflineFigures f = offline_figures(t, m);
    EXPECT_LT(part_rmse(f.merged, 0), 0.8 * map_rmse(f.a_alone))
        << "A's part: " << map_rmse(f.a_alone) << " m alone, " << part_rmse(f.merged, 0) << " m merged";
    EXPECT_LT(part_rmse(f.merged, 1), 0.8 * map_rmse(f.b_alone))
        << "B's part: " << map_rmse(f.b_alone) << " m alone, " << part_rmse(f.merged, 1) << " m merged";
    // The two robots drove 29 m of the single robot's 52; their map is far
    // truer than its whole route (0.24 against 1.0 m on seed 1).
    EXPECT_LT(map_rmse(f.merged), map_rmse(f.single));
}

// Roads seed 1 (the demo's A and B, 5 matches): the closure where B's end
// meets A's start corrects the map only once it has reached round the whole
// loop of 253 experiences. A fixed 1,000 passes left the map 0.275 m (A's part
// 0.226 m against 0.337 m alone); relaxed on until it settles (5,720 passes)
// it is 0.110 m, A's part 0.098 m.
TEST(ToolsMerge, TheJoinedGraphIsRelaxedUntilItSettles) {
#if defined(__SANITIZE_ADDRESS__)
    GTEST_SKIP() << "accuracy runs in the optimised build (the -O0 maps are bit-identical)";
#endif
    TempDir t;
    const TwoMaps m = map_apart(t, "roads");
    const RunResult r = merge_a_and_b(t, m);
    ASSERT_EQ(r.code, 0) << r.err;
    const nlohmann::json j = read_json(t / "ab.json");
    const int passes = j.at("relax_passes").get<int>();
    RecordProperty("relax_passes", std::to_string(passes));
    EXPECT_GT(passes, 1000);
    // Then solved at rest (exp_solve_at_rest): a few steps, each lowering the
    // links' weighted disagreement.
    const nlohmann::json& solve = j.at("solve");
    ASSERT_TRUE(solve.at("solved").get<bool>());
    const int steps = solve.at("iterations").get<int>();
    EXPECT_LT(solve.at("cost_after").get<double>(), solve.at("cost_before").get<double>());
    EXPECT_THAT(r.out, HasSubstr("(relaxed in " + std::to_string(passes) + " passes, solved in " +
                                 std::to_string(steps) + " steps)"));
    const nlohmann::json merged = merged_map_eval(t, m);
    RecordProperty("merged_map_rmse", std::to_string(map_rmse(merged)));
    EXPECT_LT(map_rmse(merged), 0.15);
    EXPECT_LT(part_rmse(merged, 0), 0.15);
}

TEST(ToolsMerge, EitherOrderFindsTheSamePlace) {
#if defined(__SANITIZE_ADDRESS__)
    GTEST_SKIP() << "accuracy runs in the optimised build (the -O0 maps are bit-identical)";
#endif
    TempDir t;
    const fs::path logs = t / "logs";
    const TwoMaps m = map_apart(t, "lab");
    RunResult r = run_ratslam({"merge", (m.a / "map.rsm").string(), (m.b / "map.rsm").string(), "-o",
                               (t / "AB.map").string(), "--json", (t / "ab.json").string(), "--quiet"},
                              logs);
    ASSERT_EQ(r.code, 0) << r.err;
    r = run_ratslam({"merge", (m.b / "map.rsm").string(), (m.a / "map.rsm").string(), "-o", (t / "BA.map").string(),
                     "--config", (m.a / "config.toml").string(), "--json", (t / "ba.json").string(), "--quiet"},
                    logs);
    ASSERT_EQ(r.code, 0) << r.err;
    const nlohmann::json ab = read_json(t / "ab.json"), ba = read_json(t / "ba.json");
    EXPECT_EQ(ab.at("templates"), ba.at("templates"));
    EXPECT_EQ(ab.at("experiences"), ba.at("experiences"));
    EXPECT_LT(merge_place_error(m, ba, "B", "A"), 1.0);
    // The two map transforms are each other's inverse, to the mismatch of the
    // matched pair: rotations opposite within a few degrees.
    EXPECT_NEAR(ab.at("g").at("rot").get<double>(), -ba.at("g").at("rot").get<double>(), 0.1);
}

TEST(ToolsMerge, AliasedMapsDoNotMergeFalsely) {
#if defined(__SANITIZE_ADDRESS__)
    GTEST_SKIP() << "accuracy runs in the optimised build (the -O0 maps are bit-identical)";
#endif
    TempDir t;
    const TwoMaps m = map_apart(t, "aliased");
    const RunResult r = run_ratslam({"merge", (m.a / "map.rsm").string(), (m.b / "map.rsm").string(), "-o",
                                     (t / "AB.map").string(), "--json", (t / "ab.json").string()},
                                    t / "logs");
    const nlohmann::json j = read_json(t / "ab.json");
    RecordProperty("exit", std::to_string(r.code));
    if (r.code == 3) {
        EXPECT_FALSE(j.at("merged").get<bool>());
        EXPECT_FALSE(fs::exists(t / "AB.map"));
        EXPECT_THAT(r.err, HasSubstr("no shared place"));
        return;
    }
    ASSERT_EQ(r.code, 0) << r.err;
    const double err = merge_place_error(m, j, "A", "B");
    RecordProperty("merge_place_error_m", std::to_string(err));
    EXPECT_LT(err, 1.0) << "a false merge";
    for (const nlohmann::json& c : j.at("closures"))
        EXPECT_LT(merge_place_error(m, c, "A", "B"), 1.0)
            << "a false closure: " << c;
}

TEST(ToolsMerge, BadInputIsRefusedAndWritesNothing) {
    TempDir t;
    const fs::path logs = t / "logs";
    const fs::path a = simulate_loop(t / "sim", 1);
    ASSERT_FALSE(a.empty());
    RunResult r = run_ratslam({"replay", a.string(), "--out", (t / "m").string(), "--quiet", "--no-progress"}, logs);
    ASSERT_EQ(r.code, 0) << r.err;
    const std::string map = (t / "m" / "map.rsm").string();
    fs::create_directories(t / "o");
    // The same robot twice.
    r = run_ratslam({"merge", map, map, "-o", (t / "o" / "x.map").string()}, logs);
    EXPECT_EQ(r.code, 1);
    EXPECT_THAT(r.err, HasSubstr("both made by robot 0"));
    // A missing file is named.
    r = run_ratslam({"merge", map, (t / "nope.map").string(), "-o", (t / "o" / "x.map").string()}, logs);
    EXPECT_EQ(r.code, 1);
    EXPECT_THAT(r.err, HasSubstr("nope.map"));
    // A file that is not a map.
    write_text(t / "junk.map", "not a map");
    r = run_ratslam({"merge", map, (t / "junk.map").string(), "-o", (t / "o" / "x.map").string()}, logs);
    EXPECT_EQ(r.code, 1);
    EXPECT_THAT(r.err, HasSubstr("junk.map"));
    // No output named, or one map only.
    EXPECT_EQ(run_ratslam({"merge", map, map}, logs).code, 2);
    EXPECT_EQ(run_ratslam({"merge", map, "-o", (t / "o" / "x.map").string()}, logs).code, 2);
    EXPECT_EQ(run_ratslam({"merge", map, map, "-o", (t / "o" / "x.map").string(), "--merge-matches", "0"}, logs).code,
              2);
    EXPECT_TRUE(list_tree(t / "o").empty());
}

}  // namespace
}  // namespace ratslam::tools_test
