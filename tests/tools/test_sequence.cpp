// `ratslam sequence`: video sharing (thesis section 3.3.1) — several recordings
// played one after another as one dataset, and virtual turns.
#include <fstream>
#include <string>

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include "tool_test_util.hpp"

namespace ratslam::tools_test {
namespace {

using ::testing::HasSubstr;

std::vector<std::vector<double>> numbers(const fs::path& csv) {
    std::vector<std::vector<double>> rows;
    const std::vector<std::string> lines = read_lines(csv);
    for (std::size_t i = 1; i < lines.size(); ++i) {
        std::vector<double> row;
        std::size_t start = 0;
        while (start <= lines[i].size()) {
            const std::size_t comma = lines[i].find(',', start);
            row.push_back(std::stod(lines[i].substr(start, comma - start)));
            if (comma == std::string::npos) break;
            start = comma + 1;
        }
        rows.push_back(row);
    }
    return rows;
}

TEST(ToolsSequence, SegmentsPlayOnOneContinuousTimeline) {
    TempDir t;
    const fs::path logs = t / "logs";
    const fs::path a = simulate_loop(t / "sim", 1);
    ASSERT_FALSE(a.empty());
    const fs::path seq = t / "seq";
    RunResult r = run_ratslam({"sequence", a.string() + "@0:300", a.string() + "@500:800", "--out", seq.string()}, logs);
    ASSERT_EQ(r.code, 0) << r.err;
    EXPECT_EQ(dataset_frames(seq), 600u);
    const auto odo = numbers(seq / "odometry.csv");
    const auto src = numbers(a / "odometry.csv");
    const auto truth = numbers(seq / "groundtruth.csv");
    const auto src_truth = numbers(a / "groundtruth.csv");
    ASSERT_EQ(odo.size(), 600u);
    ASSERT_EQ(truth.size(), 600u);
    for (std::size_t i = 1; i < odo.size(); ++i) ASSERT_GT(odo[i][0], odo[i - 1][0]) << "time not increasing at " << i;
    // The second segment starts one frame interval after the first ended, with
    // no motion into it; within a segment motion and truth are the source's.
    EXPECT_NEAR(odo[300][0] - odo[299][0], src[299][0] - src[298][0], 1e-9);
    EXPECT_EQ(odo[300][1], 0.0);
    EXPECT_EQ(odo[300][2], 0.0);
    EXPECT_EQ(odo[301][1], src[501][1]);
    EXPECT_EQ(odo[301][2], src[501][2]);
    EXPECT_EQ(truth[301][1], src_truth[501][1]);
    EXPECT_NEAR(odo[301][0] - odo[300][0], src[501][0] - src[500][0], 1e-9);
    // Frames are the source's frames, in order.
    EXPECT_EQ(read_text(seq / "frames" / "000300.pgm"), read_text(a / "frames" / "000500.pgm"));
    EXPECT_EQ(read_text(seq / "frames" / "000000.pgm"), read_text(a / "frames" / "000000.pgm"));
    EXPECT_TRUE(fs::is_regular_file(seq / "config.ini"));
    const std::vector<std::string> table = read_lines(seq / "sequence.csv");
    ASSERT_EQ(table.size(), 3u);
    EXPECT_THAT(table[2], HasSubstr(",500,800,300,300,"));
    EXPECT_THAT(table[2], ::testing::EndsWith(",0"));  // not a virtual turn
    // The joint between frames 800 and 500 of the source is a gap in the odometry.
    EXPECT_EQ(read_lines(seq / "odometry_gaps.csv"), (std::vector<std::string>{"frame", "300"}));
    // And the result replays.
    r = run_ratslam({"replay", seq.string(), "--out", (t / "map").string(), "--quiet", "--no-progress"}, logs);
    ASSERT_EQ(r.code, 0) << r.err;
}

TEST(ToolsSequence, ASegmentThatContinuesItsRecordingKeepsItsMotion) {
    // DATASET@0:300 DATASET@300:600 is DATASET@0:600: no gap, the same
    // motion and times, the same map.
    TempDir t;
    const fs::path logs = t / "logs";
    const fs::path a = simulate_loop(t / "sim", 1);
    ASSERT_FALSE(a.empty());
    RunResult r = run_ratslam(
        {"sequence", a.string() + "@0:300", a.string() + "@300:600", "--out", (t / "two").string()}, logs);
    ASSERT_EQ(r.code, 0) << r.err;
    EXPECT_THAT(r.out, ::testing::Not(HasSubstr("odometry gap")));
    r = run_ratslam({"sequence", a.string() + "@0:600", "--out", (t / "one").string()}, logs);
    ASSERT_EQ(r.code, 0) << r.err;
    EXPECT_EQ(read_lines(t / "two" / "odometry_gaps.csv"), (std::vector<std::string>{"frame"}));
    EXPECT_EQ(read_text(t / "two" / "odometry.csv"), read_text(t / "one" / "odometry.csv"));
    for (const char* name : {"one", "two"}) {
        r = run_ratslam({"replay", (t / name).string(), "--out", (t / (std::string("map-") + name)).string(),
                         "--quiet", "--no-progress"},
                        logs);
        ASSERT_EQ(r.code, 0) << r.err;
    }
    EXPECT_EQ(read_text(t / "map-two" / "experiences.csv"), read_text(t / "map-one" / "experiences.csv"));
}

TEST(ToolsSequence, RecordingsThatDoNotMeetAreJoinedByTheirViewsNotByTheJoint) {
    // lab: robot A drives two small turns from (3.5, 1.7); robot B starts
    // 4.8 m away and ends at A's start. Played A then B, nothing links A's
    // last place to B's first: B's experiences are an island until B sees
    // A's places, and the map is as good as one robot driving both routes.
    // With the joint taken as no motion (odometry_gaps.csv removed: the
    // recordings simply concatenated) the map says B started where A ended
    // (lab seed 1: ATE 0.095 m with the gap, 0.953 m without, 0.085 m single;
    // before exp_step_keeps_travel 0.099, 0.116 m single).
    TempDir t;
    const fs::path logs = t / "logs";
    RunResult r = run_ratslam({"sim", "lab", "--out", (t / "sim").string(), "--seed", "1"}, logs);
    ASSERT_EQ(r.code, 0) << r.err;
    const fs::path seq = t / "seq";
    r = run_ratslam({"sequence", (t / "sim" / "A").string(), (t / "sim" / "B").string(), "--out", seq.string()},
                    logs);
    ASSERT_EQ(r.code, 0) << r.err;
    EXPECT_THAT(r.out, HasSubstr("(after an odometry gap)"));
    const fs::path joined = t / "joined";
    fs::copy(seq, joined, fs::copy_options::recursive);
    fs::remove(joined / "odometry_gaps.csv");
    auto ate = [&](const fs::path& dataset, const std::string& name) {
        const RunResult rr =
            run_ratslam({"replay", dataset.string(), "--out", (t / name).string(), "--quiet", "--no-progress"}, logs);
        EXPECT_EQ(rr.code, 0) << rr.err;
        return trajectory_ate(t.path(), t / name, dataset, name + "-eval");
    };
    const double with_gap = ate(seq, "gap"), concatenated = ate(joined, "concatenated"),
                 single = ate(t / "sim" / "single", "single");
    const nlohmann::json summary = read_json(t / "gap" / "summary.json");
    EXPECT_EQ(summary.at("odometry_gaps").get<int>(), 1);
    EXPECT_EQ(summary.at("tracks_lost").get<int>(), 1);
    EXPECT_EQ(read_json(t / "concatenated" / "summary.json").at("odometry_gaps").get<int>(), 0);
    RecordProperty("ate_with_gap", std::to_string(with_gap));
    RecordProperty("ate_concatenated", std::to_string(concatenated));
    RecordProperty("ate_single", std::to_string(single));
    EXPECT_LT(with_gap, 0.5 * concatenated);
    EXPECT_LT(with_gap, 1.25 * single);
}

TEST(ToolsSequence, VirtualTurnCostsNoRecordingTimeAndRelocalisesIntoTheFirstTurn) {
    TempDir t;
    const fs::path logs = t / "logs";
    RunResult r = run_ratslam({"sim", "lab", "--out", (t / "sim").string(), "--seed", "1"}, logs);
    ASSERT_EQ(r.code, 0) << r.err;
    const fs::path a = t / "sim" / "A";  // robot A: two small turns, ending where it started
    const fs::path seq = t / "seq";
    r = run_ratslam({"sequence", a.string(), a.string(), "--out", seq.string()}, logs);
    ASSERT_EQ(r.code, 0) << r.err;
    EXPECT_THAT(r.out, HasSubstr("(virtual turn)"));
    const std::vector<std::string> rows = read_lines(seq / "sequence.csv");
    ASSERT_EQ(rows.size(), 3u);
    EXPECT_THAT(rows[2], ::testing::EndsWith(",0,1"));  // recording 0 s, virtual

    struct Mapped {
        unsigned closures = 0, experiences = 0;
        double ate = 0.0;
    };
    // Replays `dataset` with `config_line` added to its config.ini (and
    // `set`, KEY=VALUE, over a key it has already).
    auto map = [&](const fs::path& dataset, const std::string& name, const std::string& config_line,
                   const std::string& set = "") {
        const fs::path copy = t / ("in-" + name);
        fs::copy(dataset, copy, fs::copy_options::recursive);
        std::ofstream(copy / "config.ini", std::ios::app) << config_line << "\n";
        std::vector<std::string> args = {"replay", copy.string(), "--out", (t / name).string(), "--quiet", "--no-progress"};
        if (!set.empty()) args.insert(args.end(), {"--set", set});
        const RunResult rr = run_ratslam(args, logs);
        EXPECT_EQ(rr.code, 0) << rr.err;
        const nlohmann::json summary = read_json(t / name / "summary.json");
        return Mapped{summary.at("loop_closures").get<unsigned>(), summary.at("experiences").get<unsigned>(),
                      trajectory_ate(t.path(), t / name, copy, name + "-eval")};
    };
    // The virtual turn relocalises into the first turn's experiences and
    // follows them: no new place, and the map as true as after one turn.
    const Mapped once = map(a, "once", "exp_stay_on_same_view=1");
    const Mapped twice = map(seq, "twice", "exp_stay_on_same_view=1");
    // A ends where it started: the view goes on across the joint, so the
    // robot does not lose track there.
    const nlohmann::json twice_summary = read_json(t / "twice" / "summary.json");
    EXPECT_EQ(twice_summary.at("odometry_gaps").get<int>(), 1);
    EXPECT_EQ(twice_summary.at("tracks_lost").get<int>(), 0);
    RecordProperty("experiences_one_turn", std::to_string(once.experiences));
    RecordProperty("experiences_with_virtual_turn", std::to_string(twice.experiences));
    EXPECT_GE(once.closures, 1u);
    EXPECT_LE(twice.experiences, once.experiences + 2);
    EXPECT_LE(twice.ate, 1.05 * once.ate) << "once " << once.ate << " m, twice " << twice.ate << " m";
    // A switch waits through a frame that matches no better while the view
    // still matches its template best (exp_settle_patience_frames): ended at
    // the first such frame, the second turn steps onto the first turn's
    // experiences short of their places (0.45 m for 14 frames after its start).
    // (lab's exp_doubtful_match, off here, would wait through that one too:
    // its best error, 0.0442, is doubtful.)
    const Mapped twice_hasty =
        map(seq, "twice-hasty", "exp_stay_on_same_view=1\nexp_settle_patience_frames=1", "exp_doubtful_match=0");
    RecordProperty("ate_with_virtual_turn_patience_1", std::to_string(twice_hasty.ate));
    EXPECT_GT(twice_hasty.ate, 1.2 * once.ate) << "once " << once.ate << " m";
    // Under OpenRatSLAM's rule the second turn closes more loops, as in the
    // thesis, by making more experiences of the views it sees again; here
    // that makes the map worse (lab seed 1: 1 -> 7 closures, ATE 0.129 ->
    // 0.200 m).
    const Mapped once_or = map(a, "once-or", "exp_stay_on_same_view=0");
    const Mapped twice_or = map(seq, "twice-or", "exp_stay_on_same_view=0");
    RecordProperty("closures_one_turn_openratslam", std::to_string(once_or.closures));
    RecordProperty("closures_with_virtual_turn_openratslam", std::to_string(twice_or.closures));
    EXPECT_GT(twice_or.closures, once_or.closures);
    EXPECT_GT(twice_or.experiences, once_or.experiences);
}

TEST(ToolsSequence, BadSegmentsFailWithoutOutput) {
    TempDir t;
    const fs::path logs = t / "logs";
    const fs::path a = simulate_loop(t / "sim", 1);
    ASSERT_FALSE(a.empty());
    RunResult r = run_ratslam({"sim", "circle", "--out", (t / "pano").string()}, logs);
    ASSERT_EQ(r.code, 0) << r.err;
    const fs::path seq = t / "seq";
    r = run_ratslam({"sequence", a.string(), (t / "pano" / "A").string(), "--out", seq.string()}, logs);
    EXPECT_EQ(r.code, 1);
    EXPECT_THAT(r.err, HasSubstr("120x24"));  // the panoramic frames are another size
    EXPECT_FALSE(fs::exists(seq));
    r = run_ratslam({"sequence", a.string() + "@5000:6000", "--out", seq.string()}, logs);
    EXPECT_EQ(r.code, 1);
    EXPECT_THAT(r.err, HasSubstr("no frames"));
    r = run_ratslam({"sequence", a.string() + "@x", "--out", seq.string()}, logs);
    EXPECT_EQ(r.code, 2);
    // Frame numbers are digits: "-1" is no frame 2^64 - 1.
    for (const char* range : {"@-1:5", "@+1:5", "@ 1:5", "@1:-5", "@1:5x"}) {
        r = run_ratslam({"sequence", a.string() + range, "--out", seq.string()}, logs);
        EXPECT_EQ(r.code, 2) << range;
        EXPECT_THAT(r.err, HasSubstr(std::string("segment '") + a.string() + range + "'")) << range;
    }
    r = run_ratslam({"sequence", (t / "nowhere").string(), "--out", seq.string()}, logs);
    EXPECT_EQ(r.code, 1);
    EXPECT_THAT(r.err, HasSubstr("nowhere"));
    EXPECT_FALSE(fs::exists(seq));
    // Nothing half-written beside the target either.
    for (const std::string& p : list_tree(t.path()))
        EXPECT_THAT(p, ::testing::Not(HasSubstr(".seq.tmp"))) << p;
}

}  // namespace
}  // namespace ratslam::tools_test
