// `ratslam fleet`: robots mapping at the same time, sharing only deltas,
// merging on the fly. Each must merge where the paths really share a place,
// end with the same structure as its peers, and an aliased world must not
// merge falsely.
#include <cmath>
#include <string>
#include <vector>

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include "tool_test_util.hpp"

namespace ratslam::tools_test {
namespace {

using ::testing::HasSubstr;

constexpr double kPi = 3.14159265358979323846;

struct FleetRun {
    RunResult run;
    nlohmann::json fleet;
    fs::path sim, out;
};

FleetRun run_fleet(const TempDir& t, const std::string& scenario, const std::vector<std::string>& robots, int seed = 1,
                   const std::vector<std::string>& options = {}, const std::vector<std::string>& sim_options = {}) {
    FleetRun f;
    f.sim = t / "sim";
    f.out = t / "fleet";
    std::vector<std::string> sim = {"sim", scenario, "--out", f.sim.string(), "--seed", std::to_string(seed)};
    sim.insert(sim.end(), sim_options.begin(), sim_options.end());
    RunResult r = run_ratslam(sim, t / "logs");
    EXPECT_EQ(r.code, 0) << r.err;
    std::vector<std::string> args = {"fleet"};
    for (const std::string& robot : robots) args.push_back((f.sim / robot).string());
    args.insert(args.end(), {"--out", f.out.string()});
    args.insert(args.end(), options.begin(), options.end());
    f.run = run_ratslam(args, t / "logs");
    if (f.run.code == 0) f.fleet = read_json(f.out / "fleet.json");
    return f;
}

// True distance between the two experiences a merge matched (robot i drives
// robots[i]).
double merge_place_error(const FleetRun& f, const nlohmann::json& merge, const std::vector<std::string>& robots) {
    const nlohmann::json& own = merge.at("own_experience");
    const nlohmann::json& peer = merge.at("peer_experience");
    const auto a = truth_position(f.sim / robots.at(own.at(0).get<std::size_t>()), own.at(2).get<double>());
    const auto b = truth_position(f.sim / robots.at(peer.at(0).get<std::size_t>()), peer.at(2).get<double>());
    return std::hypot(a.first - b.first, a.second - b.second);
}

// The merges of every robot of `f` whose matched places are more than 1 m
// apart on the ground truth.
int false_merges(const FleetRun& f, const std::vector<std::string>& robots) {
    int n = 0;
    for (const auto& r : f.fleet.at("robots"))
        for (const auto& m : r.at("merges")) n += merge_place_error(f, m, robots) > 1.0 ? 1 : 0;
    return n;
}

// Replays each of the simulation's recordings `names` on its own into t/alone<NAME>.
bool replay_alone(const TempDir& t, const FleetRun& f, const std::vector<std::string>& names) {
    for (const std::string& name : names) {
        const RunResult r = run_ratslam({"replay", (f.sim / name).string(), "--out", (t / ("alone" + name)).string(),
                                         "--quiet", "--no-progress"},
                                        t / "logs");
        EXPECT_EQ(r.code, 0) << name << ": " << r.err;
        if (r.code != 0) return false;
    }
    return true;
}

TEST(ToolsFleet, CircleRobotsMergeWhereTheyMeetAndEndWithOneStructure) {
#if defined(__SANITIZE_ADDRESS__)
    GTEST_SKIP() << "accuracy runs in the optimised build";
#endif
    TempDir t;
    const std::vector<std::string> robots = {"A", "B"};
    const FleetRun f = run_fleet(t, "circle", robots);
    ASSERT_EQ(f.run.code, 0) << f.run.err;
    EXPECT_THAT(f.run.err, HasSubstr("merged robot"));
    EXPECT_TRUE(f.fleet.at("converged").get<bool>());
    const nlohmann::json& rs = f.fleet.at("robots");
    ASSERT_EQ(rs.size(), 2u);
    EXPECT_EQ(rs[0].at("digest"), rs[1].at("digest"));
    for (const auto& r : rs) {
        // fleet.json says why runs of evidence were cancelled.
        const nlohmann::json& d = r.at("deltas");
        for (const char* why : {"merges_cancelled", "cancelled_disagreeing", "cancelled_rival", "cancelled_unseen",
                                "cancelled_ambiguous"})
            EXPECT_TRUE(d.at(why).is_number_unsigned()) << why;
        ASSERT_EQ(r.at("merges").size(), 1u) << r.at("name");
        const double err = merge_place_error(f, r.at("merges")[0], robots);
        RecordProperty("merge_place_error_m_" + r.at("name").get<std::string>(), std::to_string(err));
        EXPECT_LT(err, 1.0) << r.at("name") << " merged on views of different places";
    }

    // Each robot's map holds both robots' experiences; against the truth it
    // is close to the single robot's map of the same route, and B's
    // experiences correct A's part (A alone drifts).
    const fs::path logs = t / "logs";
    RunResult r = run_ratslam({"replay", (f.sim / "single").string(), "--out", (t / "single").string(), "--quiet",
                               "--no-progress"},
                              logs);
    ASSERT_EQ(r.code, 0) << r.err;
    r = run_ratslam({"replay", (f.sim / "A").string(), "--out", (t / "alone").string(), "--quiet", "--no-progress"},
                    logs);
    ASSERT_EQ(r.code, 0) << r.err;
    const nlohmann::json single =
        experience_eval(t.path(), {(t / "single").string(), "--truth", (f.sim / "single").string()}, "single");
    const nlohmann::json alone = experience_eval(t.path(), {(t / "alone").string(), "--truth", (f.sim / "A").string()}, "alone");
    const nlohmann::json merged = experience_eval(
        t.path(), {(f.out / "A").string(), "--truth", (f.sim / "A").string(), "--truth-of", "1=" + (f.sim / "B").string()},
        "merged");
    RecordProperty("single_rmse", std::to_string(map_rmse(single)));
    RecordProperty("fleet_rmse", std::to_string(map_rmse(merged)));
    // Measured 0.077 m against 0.066 m (+16%): seed 1 is one of the 3 of
    // 24 where the fleet's map is not within 10% of the single robot's
    // (docs/fleet.md, "Over seeds"); before exp_settle_frames was on by
    // default, 0.059 against 0.056 m, and within 10% on 11 of 24.
    EXPECT_LE(map_rmse(merged), 1.2 * map_rmse(single)) << "fleet " << map_rmse(merged) << " m, single " << map_rmse(single) << " m";
    const double a_after = part_rmse(merged, 0);
    ASSERT_GE(a_after, 0.0);
    EXPECT_LT(a_after, 0.8 * map_rmse(alone)) << "A's part " << map_rmse(alone) << " m alone, " << a_after << " m after";
}

TEST(ToolsFleet, LabFleetMapIsWithinTenPercentOfTheSingleRobotAndKeepsEachRobotsPart) {
#if defined(__SANITIZE_ADDRESS__)
    GTEST_SKIP() << "accuracy runs in the optimised build";
#endif
    TempDir t;
    const std::vector<std::string> robots = {"A", "B"};
    // Robots without a compass: a run must stand confirm_m (5 m). With the
    // compass (the default) the run need stand only confirm_compass_m (2 m);
    // on this seed B then merges earlier and A's part is barely better than
    // alone (0.0859 against 0.0863 m; docs/fleet.md, "Compass").
    const FleetRun f = run_fleet(t, "lab", robots, 1, {"--compass-deg", "0"});
    ASSERT_EQ(f.run.code, 0) << f.run.err;
    EXPECT_TRUE(f.fleet.at("converged").get<bool>());
    for (const auto& r : f.fleet.at("robots")) {
        ASSERT_EQ(r.at("merges").size(), 1u);
        EXPECT_LT(merge_place_error(f, r.at("merges")[0], robots), 1.0);
    }
    ASSERT_TRUE(replay_alone(t, f, {"single", "A", "B"}));
    const nlohmann::json single =
        experience_eval(t.path(), {(t / "alonesingle").string(), "--truth", (f.sim / "single").string()}, "single");
    for (int i = 0; i < 2; ++i) {
        const std::string robot = robots[i];
        const std::string other = i == 0 ? "1=" + (f.sim / "B").string() : "0=" + (f.sim / "A").string();
        const nlohmann::json merged = experience_eval(
            t.path(), {(f.out / robot).string(), "--truth", (f.sim / robot).string(), "--truth-of", other}, "merged" + robot);
        RecordProperty("fleet_rmse_" + robot, std::to_string(map_rmse(merged)));
        EXPECT_LE(map_rmse(merged), 1.1 * map_rmse(single)) << robot << ": fleet " << map_rmse(merged) << " m, single "
                                                     << map_rmse(single) << " m";
        // Each robot's part keeps the shape it has in its own map, within 10%:
        // each closes its own loops here, and waiting for the best match
        // (exp_settle_frames) leaves the other robot little to correct.
        // Measured A 0.055 -> 0.058 m. Before exp_settle_frames was on by
        // default each part was truer in the fleet: A 0.086 -> 0.062 m, B
        // 0.116 -> 0.097 m.
        const nlohmann::json alone = experience_eval(
            t.path(), {(t / ("alone" + robot)).string(), "--truth", (f.sim / robot).string()}, "alone" + robot);
        RecordProperty("alone_rmse_" + robot, std::to_string(map_rmse(alone)));
        RecordProperty("part_rmse_" + robot, std::to_string(part_rmse(merged, i)));
        EXPECT_LT(part_rmse(merged, i), 1.1 * map_rmse(alone))
            << robot << "'s part: " << map_rmse(alone) << " m alone, " << part_rmse(merged, i) << " m in the fleet";
    }
}

// For the figures of a merge step by step, each robot keeps its map as it was
// just before and just after each merge; a merge never moves the robot's own
// experiences (each keeps its own frame), so its part is the same in both.
TEST(ToolsFleet, EachMergeKeepsTheRobotsMapJustBeforeAndJustAfterIt) {
    TempDir t;
    // An earlier run's merge of a robot that this run does not have must not survive.
    fs::create_directories(t / "fleet" / "A");
    write_text(t / "fleet" / "A" / "merge-7-own.rsm", "stale");
    const std::vector<std::string> robots = {"A", "B"};
    const FleetRun f = run_fleet(t, "lab", robots);
    ASSERT_EQ(f.run.code, 0) << f.run.err;
    EXPECT_FALSE(fs::exists(f.out / "A" / "merge-7-own.rsm"));
    for (int i = 0; i < 2; ++i) {
        const nlohmann::json& r = f.fleet.at("robots")[static_cast<std::size_t>(i)];
        ASSERT_EQ(r.at("merges").size(), 1u);
        const nlohmann::json& merge = r.at("merges")[0];
        const int peer = merge.at("peer").get<int>();
        ASSERT_EQ(peer, 1 - i);
        const std::string own_name = "merge-" + std::to_string(peer) + "-own.rsm";
        const std::string shared_name = "merge-" + std::to_string(peer) + "-shared.rsm";
        EXPECT_EQ(merge.at("maps"), nlohmann::json::array({own_name, shared_name}));
        const fs::path dir = f.out / robots[static_cast<std::size_t>(i)];
        const std::string truth = (f.sim / robots[static_cast<std::size_t>(i)]).string();
        const std::string other = std::to_string(peer) + "=" + (f.sim / robots[static_cast<std::size_t>(peer)]).string();
        const nlohmann::json own =
            experience_eval(t.path(), {(dir / own_name).string(), "--truth", truth}, "own" + std::to_string(i));
        const nlohmann::json shared = experience_eval(
            t.path(), {(dir / shared_name).string(), "--truth", truth, "--truth-of", other}, "shared" + std::to_string(i));
        // Before: the robot's experiences made up to the merge, its alone.
        const double t_merge = merge.at("t").get<double>();
        std::size_t made = 0;
        for (const Row& e : csv_rows(dir / "experiences.csv"))
            if (e.cells[1] == std::to_string(i) && e.num(3) <= t_merge) ++made;
        ASSERT_GT(made, 5u);
        EXPECT_EQ(own.at("experiences").get<std::size_t>(), made);
        EXPECT_EQ(own.at("robots").size(), 1u);
        // After: the peer's too, and the robot's own part exactly where it was.
        EXPECT_GT(shared.at("experiences").get<std::size_t>(), made);
        EXPECT_EQ(shared.at("robots").size(), 2u);
        EXPECT_NEAR(part_rmse(shared, i), part_rmse(own, i), 1e-12);
        EXPECT_NEAR(part_rmse(own, i), map_rmse(own), 1e-12);
    }
}

TEST(ToolsFleet, LabSeed2MergesThoughTheRobotsTemplatesLagTheirViewsOnTheBends) {
#if defined(__SANITIZE_ADDRESS__)
    GTEST_SKIP() << "accuracy runs in the optimised build";
#endif
    // On lab seed 2 robot B's template of a bend was often learned a few
    // frames before the view that matched A's: judged by B's experience of
    // that template, B's matches disagreed by 14 degrees among themselves
    // and every run was cancelled (no merge, A's map 0.27 m). Judged by where
    // B was when it saw each view, they agree.
    TempDir t;
    const std::vector<std::string> robots = {"A", "B"};
    const FleetRun f = run_fleet(t, "lab", robots, 2);
    ASSERT_EQ(f.run.code, 0) << f.run.err;
    EXPECT_TRUE(f.fleet.at("converged").get<bool>());
    for (const auto& r : f.fleet.at("robots")) {
        ASSERT_EQ(r.at("merges").size(), 1u) << r.at("name");
        const double err = merge_place_error(f, r.at("merges")[0], robots);
        RecordProperty("merge_place_error_m_" + r.at("name").get<std::string>(), std::to_string(err));
        EXPECT_LT(err, 0.5) << r.at("name") << " merged on views of different places";
    }
    ASSERT_TRUE(replay_alone(t, f, {"single", "A"}));
    const nlohmann::json single =
        experience_eval(t.path(), {(t / "alonesingle").string(), "--truth", (f.sim / "single").string()}, "single");
    const nlohmann::json alone =
        experience_eval(t.path(), {(t / "aloneA").string(), "--truth", (f.sim / "A").string()}, "aloneA");
    const nlohmann::json merged = experience_eval(
        t.path(), {(f.out / "A").string(), "--truth", (f.sim / "A").string(), "--truth-of", "1=" + (f.sim / "B").string()},
        "merged");
    RecordProperty("fleet_rmse", std::to_string(map_rmse(merged)));
    RecordProperty("single_rmse", std::to_string(map_rmse(single)));
    // Measured 0.066 m against the single robot's 0.102 m; A's part 0.052 m
    // alone, 0.057 m merged, 10.2% worse (with lab's exp_doubtful_match, which
    // took the single robot from 0.133 m; before it: 0.064 m, A's part 0.052
    // -> 0.056 m) (before exp_settle_frames was on by default:
    // 0.088 m against 0.231 m, A's part 0.123 -> 0.092 m, B's 0.081 -> 0.069
    // m). (Under OpenRatSLAM's
    // experience rule, exp_stay_on_same_view = 0: 0.188 against 0.259 m, A's
    // part 0.285 -> 0.250 m, B's worse merged, 0.075 -> 0.095 m.) With
    // `seen` set to `transform` it still does not merge (A's map, 0.122 m).
    EXPECT_LE(map_rmse(merged), 1.1 * map_rmse(single)) << "fleet " << map_rmse(merged) << " m, single "
                                                       << map_rmse(single) << " m";
    EXPECT_LT(part_rmse(merged, 0), 1.15 * map_rmse(alone)) << "A's part: " << map_rmse(alone) << " m alone, "
                                                     << part_rmse(merged, 0) << " m in the fleet";
}

// Each seed lays out the repeated textures anew: a merge, if any, is where
// the paths really share a place. Before a confirming run had to keep being
// seen (FleetParams::confirm_gap_m) and could be cancelled by a rival
// (confirm_rival_views), seeds 7, 16, 20, 22 and 24 merged 4.7 to 6.1 m off.
// Each seed runs twice: with the robots' compasses (the default: a run they
// checked stands 2 m; seeds 2 and 15 of 1 to 24 merge on the move, seed 7 at
// rest, all truly) and without (--compass-deg 0: 5 m; none merges on the
// move, seed 7 at rest, truly: 0.04 m).
class ToolsFleetAliased : public ::testing::TestWithParam<int> {};

TEST_P(ToolsFleetAliased, SixSeedsFromThisOneDoNotMergeFalsely) {
#if defined(__SANITIZE_ADDRESS__)
    GTEST_SKIP() << "accuracy runs in the optimised build";
#endif
    const std::vector<std::string> robots = {"A", "B"};
    int merges = 0;
    for (int seed = GetParam(); seed < GetParam() + 6; ++seed)
        for (bool compass : {true, false}) {
            TempDir t;
            const FleetRun f = run_fleet(t, "aliased", robots, seed,
                                         compass ? std::vector<std::string>{} : std::vector<std::string>{"--compass-deg", "0"});
            ASSERT_EQ(f.run.code, 0) << f.run.err;
            for (const auto& r : f.fleet.at("robots"))
                for (const auto& m : r.at("merges")) {
                    EXPECT_LT(merge_place_error(f, m, robots), 1.0)
                        << "a false merge, seed " << seed << (compass ? "" : " without the compass");
                    ++merges;
                }
        }
    RecordProperty("merges", merges);
}

INSTANTIATE_TEST_SUITE_P(Seeds, ToolsFleetAliased, ::testing::Values(1, 7, 13, 19));

TEST(ToolsFleetCompass, AnAliasSeenFacingAnotherWayIsRefusedByTheCompasses) {
#if defined(__SANITIZE_ADDRESS__)
    GTEST_SKIP() << "accuracy runs in the optimised build";
#endif
    // aliased seed 5: with a run standing only 2 m, the robots merge falsely
    // (the matched places 4.7 m apart, the robots facing 99 degrees apart)
    // unless their compasses check each match.
    const std::vector<std::string> robots = {"A", "B"};
    TempDir blind;
    const FleetRun off = run_fleet(blind, "aliased", robots, 5, {"--compass-deg", "0", "--confirm-m", "2"});
    ASSERT_EQ(off.run.code, 0) << off.run.err;
    EXPECT_GT(false_merges(off, robots), 0) << "without the compass check the alias should merge (the case this test is for)";
    // Also when B's compass reads 40 degrees off its heading, within the
    // tolerance.
    for (const std::vector<std::string>& sim : {std::vector<std::string>{}, {"--compass-bias-deg", "B=40"}}) {
        TempDir checked;
        const FleetRun on = run_fleet(checked, "aliased", robots, 5, {"--confirm-compass-m", "2"}, sim);
        ASSERT_EQ(on.run.code, 0) << on.run.err;
        for (const auto& r : on.fleet.at("robots")) {
            EXPECT_EQ(r.at("merges").size(), 0u) << r.at("name") << (sim.empty() ? "" : ", B's compass 40 degrees off");
            EXPECT_GT(r.at("deltas").at("compass_disagreeing").get<std::uint64_t>(), 0u) << r.at("name");
        }
    }
}

TEST(ToolsFleetCompass, RobotsOnVisualOdometryKeepTheirCompassesAgainstAnAlias) {
#if defined(__SANITIZE_ADDRESS__)
    GTEST_SKIP() << "accuracy runs in the optimised build";
#endif
    // aliased seed 5 with --odometry visual and runs that need stand only
    // 2 m: without the compass the robots merge on an alias (measured 4.71 m
    // apart); with it every match is checked and the merge is on the true
    // place (0.11 m). Visual odometry used to drop the compass.
    const std::vector<std::string> robots = {"A", "B"};
    TempDir blind;
    const FleetRun off =
        run_fleet(blind, "aliased", robots, 5, {"--odometry", "visual", "--compass-deg", "0", "--confirm-m", "2"});
    ASSERT_EQ(off.run.code, 0) << off.run.err;
    EXPECT_GT(false_merges(off, robots), 0) << "without the compass check the alias should merge (the case this test is for)";
    TempDir checked;
    const FleetRun on = run_fleet(checked, "aliased", robots, 5, {"--odometry", "visual", "--confirm-m", "2"});
    ASSERT_EQ(on.run.code, 0) << on.run.err;
    for (const auto& r : on.fleet.at("robots")) {
        EXPECT_EQ(r.at("odometry"), "visual") << r.at("name");
        EXPECT_GT(r.at("deltas").at("compass_disagreeing").get<std::uint64_t>(), 0u) << r.at("name");
        ASSERT_EQ(r.at("merges").size(), 1u) << r.at("name");
        EXPECT_LT(merge_place_error(on, r.at("merges")[0], robots), 1.0) << r.at("name") << ": a false merge";
    }
}

TEST(ToolsFleetCompass, RoadsRobotsWithCompassesMergeWithTheDefaults) {
#if defined(__SANITIZE_ADDRESS__)
    GTEST_SKIP() << "accuracy runs in the optimised build";
#endif
    // roads' overlaps are about 3 m: shorter than confirm_m (5 m), so robots
    // without a compass never merge on the move; with their compasses a run
    // need stand 2 m. Measured on seed 1: A's part 0.337 m alone, 0.084 m merged.
    const std::vector<std::string> robots = {"A", "B"};
    TempDir t;
    const FleetRun f = run_fleet(t, "roads", robots);
    ASSERT_EQ(f.run.code, 0) << f.run.err;
    for (const auto& r : f.fleet.at("robots")) {
        ASSERT_EQ(r.at("merges").size(), 1u) << r.at("name");
        EXPECT_LT(merge_place_error(f, r.at("merges")[0], robots), 0.5) << r.at("name");
    }
    ASSERT_TRUE(replay_alone(t, f, {"A"}));
    const nlohmann::json alone =
        experience_eval(t.path(), {(t / "aloneA").string(), "--truth", (f.sim / "A").string()}, "aloneA");
    const nlohmann::json merged = experience_eval(
        t.path(), {(f.out / "A").string(), "--truth", (f.sim / "A").string(), "--truth-of", "1=" + (f.sim / "B").string()},
        "merged");
    EXPECT_LT(part_rmse(merged, 0), 0.5 * map_rmse(alone))
        << "A's part: " << map_rmse(alone) << " m alone, " << part_rmse(merged, 0) << " m in the fleet";
    // Without the compass no run of live evidence stands its 5 m ...
    TempDir blind;
    const FleetRun off = run_fleet(blind, "roads", robots, 1, {"--compass-deg", "0", "--look-back", "0"});
    ASSERT_EQ(off.run.code, 0) << off.run.err;
    for (const auto& r : off.fleet.at("robots")) EXPECT_EQ(r.at("merges").size(), 0u) << r.at("name");
    // ... but at rest each robot finds the other in its map, on one place
    // (docs/fleet.md, "Looking back at rest"; measured 0.07 and 0.03 m apart).
    TempDir later;
    const FleetRun rest = run_fleet(later, "roads", robots, 1, {"--compass-deg", "0"});
    ASSERT_EQ(rest.run.code, 0) << rest.run.err;
    for (const auto& r : rest.fleet.at("robots")) {
        ASSERT_EQ(r.at("merges").size(), 1u) << r.at("name");
        const nlohmann::json& m = r.at("merges")[0];
        EXPECT_TRUE(m.at("at_rest").get<bool>() || m.at("via") != r.at("robot_id")) << r.at("name");
        EXPECT_LT(merge_place_error(rest, m, robots), 0.5) << r.at("name");
    }
}

TEST(ToolsFleet, WhereTheRobotsMeetAgainAfterTheMergeThatLoopIsClosedToo) {
#if defined(__SANITIZE_ADDRESS__)
    GTEST_SKIP() << "accuracy runs in the optimised build";
#endif
    // roads seed 2: A and B merge at frame 283 on their first meeting, with
    // 22 and 17 joins and no closing one. A then meets B's places again
    // where its map has drifted off B's: its views match B's templates there
    // in a run that agrees among themselves, off the merge's transform
    // (MapMeetings), and A joins them (1 closure, 6 joins). Measured: the map
    // 0.101 m; the offline merge of the same two maps, which has no meetings
    // after it, 0.894 m.
    const std::vector<std::string> robots = {"A", "B"};
    TempDir t;
    const FleetRun f = run_fleet(t, "roads", robots, 2);
    ASSERT_EQ(f.run.code, 0) << f.run.err;
    std::uint32_t closures = 0, closing = 0;
    for (const auto& r : f.fleet.at("robots")) {
        ASSERT_EQ(r.at("merges").size(), 1u) << r.at("name");
        closures += r.at("meetings").at("closures").get<std::uint32_t>();
        closing += r.at("meetings").at("closing_joins").get<std::uint32_t>();
    }
    EXPECT_GE(closures, 1u);
    EXPECT_GE(closing, 5u);  // min_matches distinct views
    const nlohmann::json merged = experience_eval(
        t.path(), {(f.out / "A").string(), "--truth", (f.sim / "A").string(), "--truth-of", "1=" + (f.sim / "B").string()},
        "merged");
    EXPECT_LT(map_rmse(merged), 0.3);
}

TEST(ToolsFleet, AtRestARobotLooksThroughItsUnmergedPeersMapAndMergesThere) {
#if defined(__SANITIZE_ADDRESS__)
    GTEST_SKIP() << "accuracy runs in the optimised build";
#endif
    // roads seed 7: the stretch A and B share is B's first and A's last, so
    // B drove it before A had learned it and A reaches it as its recording
    // ends: no run of live evidence stands (none merges with --look-back 0).
    // At rest, B's templates matched against A's experiences are a run of 5
    // distinct views (the offline merge's rule), and both merge there.
    // Measured: the map 0.103 m (the offline merge's of the same maps 0.177 m).
    const std::vector<std::string> robots = {"A", "B"};
    TempDir off;
    const FleetRun never = run_fleet(off, "roads", robots, 7, {"--look-back", "0"});
    ASSERT_EQ(never.run.code, 0) << never.run.err;
    for (const auto& r : never.fleet.at("robots")) EXPECT_TRUE(r.at("merges").empty()) << r.at("name");
    TempDir t;
    const FleetRun f = run_fleet(t, "roads", robots, 7);
    ASSERT_EQ(f.run.code, 0) << f.run.err;
    std::size_t at_rest = 0;
    for (const auto& r : f.fleet.at("robots")) {
        ASSERT_EQ(r.at("merges").size(), 1u) << r.at("name");
        const nlohmann::json& m = r.at("merges")[0];
        if (m.at("at_rest").get<bool>()) {
            ++at_rest;
            EXPECT_EQ(m.at("via"), r.at("robot_id"));
            EXPECT_GE(m.at("evidence").get<int>(), 5);
        }
        EXPECT_LT(merge_place_error(f, m, robots), 0.5) << r.at("name");
    }
    EXPECT_GE(at_rest, 1u);
    EXPECT_TRUE(f.fleet.at("settled").get<bool>());
    const nlohmann::json merged = experience_eval(
        t.path(), {(f.out / "A").string(), "--truth", (f.sim / "A").string(), "--truth-of", "1=" + (f.sim / "B").string()},
        "merged");
    EXPECT_LT(map_rmse(merged), 0.2);
}

TEST(ToolsFleetCompass, ABiasWithinTheToleranceStillMergesAndOneBeyondItIsRefused) {
#if defined(__SANITIZE_ADDRESS__)
    GTEST_SKIP() << "accuracy runs in the optimised build";
#endif
    // roads seed 1 with B's compass reading off its heading (ratslam sim
    // --compass-bias-deg): at 40 degrees either way, inside the 45-degree
    // tolerance, A and B merge as without a bias (at B's frame 282); at 60
    // the check refuses matches (55 of A's, 63 of B's) and no run stands.
    const std::vector<std::string> robots = {"A", "B"};
    for (const char* bias : {"B=40", "B=-40"}) {
        TempDir t;
        const FleetRun f = run_fleet(t, "roads", robots, 1, {}, {"--compass-bias-deg", bias});
        ASSERT_EQ(f.run.code, 0) << f.run.err;
        for (const auto& r : f.fleet.at("robots")) {
            ASSERT_EQ(r.at("merges").size(), 1u) << bias << ", " << r.at("name");
            EXPECT_LT(merge_place_error(f, r.at("merges")[0], robots), 0.5) << bias << ", " << r.at("name");
        }
    }
    TempDir t;
    const FleetRun f = run_fleet(t, "roads", robots, 1, {}, {"--compass-bias-deg", "B=60"});
    ASSERT_EQ(f.run.code, 0) << f.run.err;
    for (const auto& r : f.fleet.at("robots")) {
        EXPECT_EQ(r.at("merges").size(), 0u) << r.at("name");
        EXPECT_GT(r.at("deltas").at("compass_disagreeing").get<std::uint64_t>(), 0u) << r.at("name");
    }
}

TEST(ToolsFleet, FivePeersTakingTurnsWithinTheEvidenceBudgetMergeIntoTheSameGroups) {
#if defined(__SANITIZE_ADDRESS__)
    GTEST_SKIP() << "accuracy runs in the optimised build";
#endif
    // roads A..E, seed 1: each robot has four peers. With room for one peer's
    // templates a frame (--evidence-per-frame 1: one peer a frame, in turn)
    // the robots group as with no limit (all five one structure), each merge
    // on the place both saw. Measured: A merged C at its frame 59 instead of
    // 51, D and E each other at 211 instead of 197.
    const std::vector<std::string> robots = {"A", "B", "C", "D", "E"};
    const std::vector<std::size_t> merges = {4, 4, 4, 4, 4};
    for (const char* per_frame : {"0", "1"}) {
        TempDir t;
        const FleetRun f = run_fleet(t, "roads", robots, 1, {"--evidence-per-frame", per_frame});
        ASSERT_EQ(f.run.code, 0) << f.run.err;
        ASSERT_EQ(f.fleet.at("robots").size(), robots.size());
        for (std::size_t i = 0; i < robots.size(); ++i) {
            const nlohmann::json& r = f.fleet.at("robots")[i];
            ASSERT_EQ(r.at("merges").size(), merges[i]) << per_frame << ", " << robots[i];
            for (const auto& m : r.at("merges")) EXPECT_LT(merge_place_error(f, m, robots), 0.5) << per_frame << ", " << robots[i];
            const std::uint64_t deferred = r.at("deltas").at("evidence_deferred").get<std::uint64_t>();
            if (per_frame[0] == '0') EXPECT_EQ(deferred, 0u) << robots[i];
            else EXPECT_GT(deferred, 0u) << robots[i];
        }
        for (std::size_t i = 1; i < robots.size(); ++i)
            EXPECT_EQ(f.fleet.at("robots")[i].at("digest"), f.fleet.at("robots")[0].at("digest")) << robots[i];
    }
}

TEST(ToolsFleet, AMergeEventOnAViewUnitedWithItsTwinStillMergesTheThirdRobot) {
    // roads A, B, C with deltas 0.3 s late: A and C drive off together and
    // never match each other's views first, so neither merges the other on
    // its own evidence. B merges A and then C at one view (its frame 282).
    // A holds that view of B's as its own twin after merging B, so it must
    // find B's merge of C by the experience, not by B's template id, or A
    // and C never become one structure.
    TempDir t;
    RunResult r = run_ratslam({"sim", "roads", "--out", (t / "sim").string(), "--seed", "1"}, t / "logs");
    ASSERT_EQ(r.code, 0) << r.err;
    r = run_ratslam({"fleet", (t / "sim" / "A").string(), (t / "sim" / "B").string(), (t / "sim" / "C").string(),
                     "--confirm-m", "2", "--latency", "0.3", "--out", (t / "fleet").string()},
                    t / "logs");
    ASSERT_EQ(r.code, 0) << r.err;
    const nlohmann::json j = read_json(t / "fleet" / "fleet.json");
    EXPECT_TRUE(j.at("converged").get<bool>());
    for (const auto& robot : j.at("robots")) {
        EXPECT_EQ(robot.at("merges").size(), 2u) << robot.at("name");
        EXPECT_EQ(robot.at("digest"), j.at("robots")[0].at("digest"));
    }
}

TEST(ToolsFleet, BadInputIsRefusedAndWritesNothing) {
    TempDir t;
    const fs::path logs = t / "logs";
    const fs::path a = simulate_loop(t / "sim", 1);
    ASSERT_FALSE(a.empty());
    RunResult r = run_ratslam({"fleet", a.string(), "--out", (t / "o").string()}, logs);
    EXPECT_EQ(r.code, 2) << "one robot is no fleet";
    r = run_ratslam({"fleet", a.string(), (t / "missing").string(), "--out", (t / "o").string()}, logs);
    EXPECT_EQ(r.code, 1);
    EXPECT_THAT(r.err, HasSubstr("missing"));
    r = run_ratslam({"fleet", a.string(), a.string(), "--latency", "-1"}, logs);
    EXPECT_EQ(r.code, 2);
    r = run_ratslam({"fleet", a.string(), a.string(), "--merge-matches", "0"}, logs);
    EXPECT_EQ(r.code, 2);
    r = run_ratslam({"fleet", a.string(), a.string(), "--confirm-gap-m", "-1"}, logs);
    EXPECT_EQ(r.code, 2);
    EXPECT_THAT(r.err, HasSubstr("--confirm-gap-m"));
    r = run_ratslam({"fleet", a.string(), a.string(), "--evidence-per-frame", "-1"}, logs);
    EXPECT_EQ(r.code, 2);
    EXPECT_THAT(r.err, HasSubstr("--evidence-per-frame expects 0..100000000, got '-1'"));
    r = run_ratslam({"fleet", a.string(), a.string(), "--odometry", "laser"}, logs);
    EXPECT_EQ(r.code, 2);
    EXPECT_THAT(r.err, HasSubstr("--odometry expects 'wheel' or 'visual', got 'laser'"));
    EXPECT_FALSE(fs::exists(t / "o"));
}

TEST(ToolsFleet, ARobotLosesTrackAtAGapInItsOdometry) {
    // A robot whose recording is two recordings played in turn (`sequence`)
    // loses track at the joint in the fleet as in replay.
    TempDir t;
    const fs::path logs = t / "logs";
    RunResult r = run_ratslam({"sim", "lab", "--out", (t / "sim").string(), "--seed", "1"}, logs);
    ASSERT_EQ(r.code, 0) << r.err;
    r = run_ratslam(
        {"sequence", (t / "sim" / "A").string(), (t / "sim" / "B").string(), "--out", (t / "AB").string()}, logs);
    ASSERT_EQ(r.code, 0) << r.err;
    r = run_ratslam({"fleet", (t / "AB").string(), (t / "sim" / "A").string(), "--out", (t / "o").string()}, logs);
    ASSERT_EQ(r.code, 0) << r.err;
    const nlohmann::json j = read_json(t / "o" / "fleet.json");
    ASSERT_EQ(j.at("robots").size(), 2u);
    EXPECT_EQ(j.at("robots")[0].at("odometry"), "wheel");
    EXPECT_EQ(j.at("robots")[0].at("odometry_gaps").get<int>(), 1);
    EXPECT_EQ(j.at("robots")[0].at("tracks_lost").get<int>(), 1);
    EXPECT_EQ(j.at("robots")[1].at("odometry_gaps").get<int>(), 0);
}

TEST(ToolsFleet, EachRobotCountsItsGatedClosuresAndDoubtfulSwitchesAsReplayDoes) {
    // `aliased` seed 1: the robots never merge, so robot A maps as alone and
    // its gate refuses the same closures. `lab` seed 8: A drops one doubtful
    // switch (its first lap's closure from 1.1 m short), before any merge.
    const auto counted = [](const FleetRun& f, const TempDir& t, const char* key) {
        const nlohmann::json alone = read_json(t / "aloneA" / "summary.json");
        EXPECT_GT(alone.at(key).get<int>(), 0) << key << ": the case counts none";
        EXPECT_EQ(f.fleet.at("robots")[0].at(key).get<int>(), alone.at(key).get<int>()) << key;
    };
    TempDir gated;
    const FleetRun aliased = run_fleet(gated, "aliased", {"A", "B"});
    ASSERT_EQ(aliased.run.code, 0) << aliased.run.err;
    ASSERT_TRUE(aliased.fleet.at("robots")[0].at("merges").empty());
    ASSERT_TRUE(replay_alone(gated, aliased, {"A"}));
    counted(aliased, gated, "closures_gated");

    TempDir doubted;
    const FleetRun lab = run_fleet(doubted, "lab", {"A", "B"}, 8);
    ASSERT_EQ(lab.run.code, 0) << lab.run.err;
    ASSERT_TRUE(replay_alone(doubted, lab, {"A"}));
    counted(lab, doubted, "switches_doubted");
}

TEST(ToolsFleet, TheSameRecordingTwiceMergesAtOnceOntoItself) {
    // Two robots driving the same recording see each other's places the
    // moment they are learned: the merge transform is the identity.
    TempDir t;
    const fs::path a = simulate_loop(t / "sim", 1);
    ASSERT_FALSE(a.empty());
    const RunResult r = run_ratslam({"fleet", a.string(), a.string(), "--out", (t / "o").string()}, t / "logs");
    ASSERT_EQ(r.code, 0) << r.err;
    const nlohmann::json j = read_json(t / "o" / "fleet.json");
    EXPECT_TRUE(j.at("converged").get<bool>());
    ASSERT_EQ(j.at("robots").size(), 2u);
    EXPECT_EQ(j.at("robots")[1].at("name"), "A_1");
    for (const auto& robot : j.at("robots")) {
        ASSERT_FALSE(robot.at("merges").empty());
        const nlohmann::json& g = robot.at("merges")[0].at("g");
        EXPECT_NEAR(g.at("tx").get<double>(), 0.0, 0.3);
        EXPECT_NEAR(g.at("ty").get<double>(), 0.0, 0.3);
        EXPECT_NEAR(g.at("rot").get<double>(), 0.0, 0.1);
    }
    for (const char* file : {"map.rsm", "experiences.csv", "links.csv", "trajectory.tum", "summary.json"}) {
        EXPECT_TRUE(fs::exists(t / "o" / "A" / file)) << file;
        EXPECT_TRUE(fs::exists(t / "o" / "A_1" / file)) << file;
    }
}

// The loop recording as t/sim/A, and a copy of it as t/sim/B whose
// config.ini a test may change: two robots on one route.
bool loop_and_its_copy(const TempDir& t, const fs::path& a, const fs::path& b) {
    if (simulate_loop(t / "sim", 1) != a) return false;
    fs::copy(a, b, fs::copy_options::recursive);
    return true;
}

// Each robot plays with its own dataset's config.ini, as on its own daemon:
// robot B's map may start facing elsewhere (exp_initial_em_deg); the merge
// turns B's map by that much more and its pose cells not at all.
TEST(ToolsFleet, EachRobotPlaysWithItsOwnConfiguration) {
    TempDir t;
    const fs::path a = t / "sim" / "A", b = t / "sim" / "B";
    ASSERT_TRUE(loop_and_its_copy(t, a, b));
    std::string ini = read_text(b / "config.ini");
    const std::string facing = "exp_initial_em_deg=0\n";
    ASSERT_NE(ini.find(facing), std::string::npos);
    ini.replace(ini.find(facing), facing.size(), "exp_initial_em_deg=90\n");
    write_text(b / "config.ini", ini);

    RunResult r = run_ratslam({"fleet", a.string(), a.string(), "--out", (t / "twin").string(), "--set", "exp_loops=7"},
                              t / "logs");
    ASSERT_EQ(r.code, 0) << r.err;
    r = run_ratslam({"fleet", a.string(), b.string(), "--out", (t / "o").string(), "--set", "exp_loops=7"}, t / "logs");
    ASSERT_EQ(r.code, 0) << r.err;
    const std::string config_a = read_text(t / "o" / "A" / "config.toml");
    const std::string config_b = read_text(t / "o" / "B" / "config.toml");
    EXPECT_NE(config_a.find("exp_initial_em_deg = 0.0"), std::string::npos);
    EXPECT_NE(config_b.find("exp_initial_em_deg = 90.0"), std::string::npos);
    EXPECT_NE(config_a.find("exp_loops = 7"), std::string::npos) << "--set is over every robot's";
    EXPECT_NE(config_b.find("exp_loops = 7"), std::string::npos) << "--set is over every robot's";

    const nlohmann::json twin = read_json(t / "twin" / "fleet.json");
    const nlohmann::json j = read_json(t / "o" / "fleet.json");
    ASSERT_FALSE(j.at("robots")[0].at("merges").empty());
    const nlohmann::json& m = j.at("robots")[0].at("merges")[0];
    EXPECT_NEAR(m.at("g").at("rot").get<double>(), -kPi / 2, 0.1);
    EXPECT_EQ(m.at("f").at(2), 0) << "B's pose cells are not turned";
    // Robot A merges the same map as with B's map facing as its own.
    EXPECT_EQ(j.at("robots")[0].at("experiences"), twin.at("robots")[0].at("experiences"));
    EXPECT_EQ(j.at("robots")[0].at("links"), twin.at("robots")[0].at("links"));
}

TEST(ToolsFleet, RobotsWhoseTemplatesOrPoseCellsDifferInShapeAreRefusedByKey) {
    TempDir t;
    const fs::path a = t / "sim" / "A", b = t / "sim" / "B";
    ASSERT_TRUE(loop_and_its_copy(t, a, b));
    write_text(b / "config.ini", read_text(b / "config.ini") + "pc_dim_th=24\n");
    const RunResult r = run_ratslam({"fleet", a.string(), b.string(), "--out", (t / "o").string()}, t / "logs");
    EXPECT_EQ(r.code, 1);
    EXPECT_THAT(r.err, HasSubstr("'pc_dim_th'"));
    EXPECT_THAT(r.err, HasSubstr((b / "config.ini").string()));
    EXPECT_THAT(r.err, HasSubstr((a / "config.ini").string()));
    EXPECT_FALSE(fs::exists(t / "o"));
}

}  // namespace
}  // namespace ratslam::tools_test
