// `ratslam demo`: the README's main job (brain-to-brain mapping on a simulated
// scenario, end to end) and its comparison over seeds.
#include <algorithm>
#include <cmath>
#include <regex>
#include <set>
#include <string>
#include <vector>

#include <gmock/gmock.h>
#include <gtest/gtest.h>
#include <opencv2/imgcodecs.hpp>

#include "tool_test_util.hpp"

namespace ratslam::tools_test {
namespace {

using ::testing::ContainsRegex;
using ::testing::HasSubstr;

const char* const kModes[] = {"sequential", "offline", "fleet"};

// The figure printed in the demo's table for one map (its row's RMSE), or -1.
double printed_rmse(const std::string& out, const std::string& row) {
    std::smatch m;
    if (!std::regex_search(out, m, std::regex(row + " +[0-9]+ +([0-9.]+)"))) return -1.0;
    return std::stod(m[1]);
}

// demo.json's tests must follow from its figures: within 10% of the single robot,
// and robot A's part better than in A's own map.
void expect_outcomes_follow_from_figures(const nlohmann::json& run) {
    const double single = run["single"]["rmse_m"].get<double>(), bound = run["within_single_bound"].get<double>();
    EXPECT_DOUBLE_EQ(bound, 0.10);
    for (const char* mode : kModes) {
        const nlohmann::json& m = run["modes"][mode];
        ASSERT_TRUE(m.contains("merged")) << mode;
        if (!m["merged"].get<bool>()) {
            EXPECT_FALSE(m.contains("rmse_m")) << mode;
            continue;
        }
        const double rmse = m["rmse_m"].get<double>();
        EXPECT_NEAR(m["change_on_single"].get<double>(), rmse / single - 1.0, 1e-12) << mode;
        EXPECT_EQ(m["within_single"].get<bool>(), rmse <= 1.1 * single) << mode;
        EXPECT_EQ(m["corrects_a"].get<bool>(), m["a_part_m"].get<double>() < run["a_alone_m"].get<double>()) << mode;
    }
}

TEST(ToolsDemo, TheMainJobMapsMergesEvaluatesAndPlotsBrainToBrain) {
    TempDir t;
    const fs::path out = t / "demo";
    const RunResult r = run_ratslam({"demo", "--out", out.string()}, t / "logs");
    ASSERT_EQ(r.code, 0) << r.err;
    EXPECT_THAT(r.out, HasSubstr("B merged into A's map at its frame"));
    EXPECT_THAT(r.out, HasSubstr("merged robot 1's map into robot 0's"));
    EXPECT_THAT(r.out, HasSubstr("both robots hold the same structure"));
    for (const char* row : {"single robot, whole route", "A and B, sequential session", "A and B, offline merge",
                            "A and B at the same time (fleet)"})
        EXPECT_THAT(r.out, HasSubstr(row));
    for (const char* png : {"map-single.png", "map-AB-sequential.png", "map-AB-offline.png", "map-AB-fleet.png"}) {
        EXPECT_TRUE(fs::is_regular_file(out / png)) << png;
        EXPECT_GT(fs::file_size(out / png), 1000u) << png;
    }
    // The merge step by step, beside the single robot and the other modes: A's map, B's
    // at the merge, the two merged then, after B mapped on; single, offline, fleet.
    EXPECT_THAT(r.out, HasSubstr("brain-to-brain.png (7 maps, 4 x 2 panels)"));
    const cv::Mat sheet = cv::imread((out / "brain-to-brain.png").string(), cv::IMREAD_COLOR);
    ASSERT_FALSE(sheet.empty());
    EXPECT_EQ(sheet.cols, 4 * 520);
    EXPECT_EQ(sheet.rows, 40 + 2 * 520);
    // And in the pose cells: A's, B's at the merge, merged, the fleet's two, the single robot.
    EXPECT_THAT(r.out, HasSubstr("pose-cells.png (6 maps, 3 x 2 panels)"));
    // The fleet's merges: each robot's own map then and merged, both at the end, the single robot.
    EXPECT_THAT(r.out, HasSubstr("fleet.png (7 maps, 4 x 2 panels)"));
    // Both merged maps hold both robots' experiences.
    for (const char* dir : {"map-AB-sequential", "map-AB-offline", "fleet/A", "fleet/B"}) {
        std::set<std::string> robots;
        const std::vector<std::string> lines = read_lines(out / dir / "experiences.csv");
        for (std::size_t i = 1; i < lines.size(); ++i) {
            const std::size_t a = lines[i].find(','), b = lines[i].find(',', a + 1);
            robots.insert(lines[i].substr(a + 1, b - a - 1));
        }
        EXPECT_EQ(robots, (std::set<std::string>{"0", "1"})) << dir;
    }
    // The figures are also in demo.json, as printed.
    const nlohmann::json run = read_json(out / "demo.json");
    ASSERT_TRUE(run.is_object());
    EXPECT_EQ(run["scenario"], "lab");
    EXPECT_EQ(run["seed"], 1);
    EXPECT_EQ(run["wheels"], "shared");
    EXPECT_EQ(run["settings"], nlohmann::json::array());
    EXPECT_NEAR(run["single"]["rmse_m"].get<double>(), printed_rmse(r.out, "single robot, whole route"), 5e-4);
    const std::pair<const char*, const char*> rows[] = {{"sequential", "A and B, sequential session"},
                                                        {"offline", "A and B, offline merge"},
                                                        {"fleet", "A and B at the same time \\(fleet\\)"}};
    for (const auto& [mode, row] : rows) {
        ASSERT_TRUE(run["modes"][mode]["merged"].get<bool>()) << mode;
        EXPECT_NEAR(run["modes"][mode]["rmse_m"].get<double>(), printed_rmse(r.out, row), 5e-4) << mode;
    }
    expect_outcomes_follow_from_figures(run);
}

// Where the robots' views never agree on a place (aliased: every corridor view
// repeats), no mode merges: the demo says so, evaluates and draws what there
// is, and succeeds, since keeping the maps apart is the right answer there.
TEST(ToolsDemo, WhereNoModeMergesTheMapsStayApartAndTheDemoSaysSo) {
    TempDir t;
    const fs::path out = t / "demo";
    // An earlier run's merged maps and pictures must not survive as if this run made them.
    fs::create_directories(out / "map-AB-offline");
    write_text(out / "map-AB-offline" / "map.rsm", "stale");
    for (const char* png : {"map-AB-sequential.png", "map-AB-offline.png", "map-AB-fleet.png", "fleet.png"})
        write_text(out / png, "stale");
    const RunResult r = run_ratslam({"demo", "--scenario", "aliased", "--out", out.string()}, t / "logs");
    ASSERT_EQ(r.code, 0) << r.err;
    EXPECT_THAT(r.out, HasSubstr("B found no consistent run of matches on A's map: no merge"));
    EXPECT_THAT(r.err, HasSubstr("ratslam merge: no shared place"));
    EXPECT_THAT(r.out, HasSubstr("no merge: each robot keeps its own map"));
    for (const char* row :
         {"A and B, sequential session", "A and B, offline merge", "A and B at the same time \\(fleet\\)"})
        EXPECT_THAT(r.out, ContainsRegex(std::string(row) + " +no merge\n")) << row;
    EXPECT_THAT(r.out, HasSubstr("no mode merged"));
    const nlohmann::json run = read_json(out / "demo.json");
    for (const char* mode : kModes) EXPECT_EQ(run["modes"][mode], nlohmann::json({{"merged", false}})) << mode;
    EXPECT_FALSE(fs::exists(out / "map-AB-offline"));
    for (const char* png : {"map-AB-sequential.png", "map-AB-offline.png", "map-AB-fleet.png", "fleet.png"})
        EXPECT_FALSE(fs::exists(out / png)) << png;
    // A's map, B's beside it, the single robot: no merged panel.
    EXPECT_THAT(r.out, HasSubstr("brain-to-brain.png (3 maps, 3 x 1 panels)"));
    EXPECT_THAT(r.out, HasSubstr("pose-cells.png (3 maps, 3 x 1 panels)"));
    EXPECT_TRUE(fs::is_regular_file(out / "map-single.png"));
}

// --seeds runs the job per seed and counts, per mode, what each achieved.
// circle seed 5 with a peer's views held to the robot's own threshold: the
// offline merge finds no run (so 1 of 2 merged there; at the scenario's
// vt_peer_match_threshold it merges).
TEST(ToolsDemo, ComparesSeedsAndCountsWhatEachModeAchieved) {
    TempDir t;
    const fs::path out = t / "demo";
    const RunResult r = run_ratslam({"demo", "--scenario", "circle", "--seeds", "5,6", "--out", out.string(), "--set",
                                     "vt_peer_match_threshold=0", "--wheels", "own"},
                                    t / "logs");
    ASSERT_EQ(r.code, 0) << r.err;
    const nlohmann::json all = read_json(out / "seeds.json");
    ASSERT_TRUE(all.is_object());
    ASSERT_EQ(all["runs"].size(), 2u);
    EXPECT_EQ(all["scenario"], "circle");
    EXPECT_EQ(all["wheels"], "own");
    EXPECT_EQ(all["settings"], nlohmann::json::array({"vt_peer_match_threshold=0"}));
    for (int i = 0; i < 2; ++i) {
        const nlohmann::json& run = all["runs"][i];
        EXPECT_EQ(run["seed"], 5 + i);
        EXPECT_EQ(run["wheels"], "own");
        // Each seed's own run, with its own demo.json and pictures.
        EXPECT_EQ(run, read_json(out / ("seed-" + std::to_string(5 + i)) / "demo.json"));
        EXPECT_TRUE(fs::is_regular_file(out / ("seed-" + std::to_string(5 + i)) / "brain-to-brain.png"));
        expect_outcomes_follow_from_figures(run);
    }
    EXPECT_FALSE(all["runs"][0]["modes"]["offline"]["merged"].get<bool>());
    // The counts and medians, recomputed from the runs.
    for (const char* mode : kModes) {
        int merged = 0, within = 0, corrects = 0;
        std::vector<double> changes;
        for (const nlohmann::json& run : all["runs"]) {
            const nlohmann::json& m = run["modes"][mode];
            if (!m["merged"].get<bool>()) continue;
            ++merged;
            within += m["within_single"].get<bool>() ? 1 : 0;
            corrects += m["corrects_a"].get<bool>() ? 1 : 0;
            changes.push_back(m["change_on_single"].get<double>());
        }
        const nlohmann::json& s = all["summary"][mode];
        EXPECT_EQ(s["seeds"], 2) << mode;
        EXPECT_EQ(s["merged"], merged) << mode;
        EXPECT_EQ(s["within_single"], within) << mode;
        EXPECT_EQ(s["corrects_a"], corrects) << mode;
        std::sort(changes.begin(), changes.end());
        const double median = changes.size() == 1 ? changes[0] : 0.5 * (changes[0] + changes[1]);
        EXPECT_NEAR(s["median_change_on_single"].get<double>(), median, 1e-12) << mode;
    }
    EXPECT_EQ(all["summary"]["offline"]["merged"], 1);
    EXPECT_THAT(r.out, ContainsRegex("\n +5 +[0-9.]+ +[0-9.]+ +[0-9.]+ +[-+][0-9]+% A [0-9.]+ +no merge +[0-9.]+"));
    EXPECT_THAT(r.out, ContainsRegex("merged +2 of 2 +1 of 2 +2 of 2\n"));
}

TEST(ToolsDemo, RefusesABadSeedList) {
    TempDir t;
    const fs::path logs = t / "logs", out = t / "demo";
    for (const char* bad : {"", "x", "3-1", "1,1", "1,", "-2", "1-101", "0-99999999999999999999"}) {
        const RunResult r = run_ratslam({"demo", "--seeds", bad, "--out", out.string()}, logs);
        EXPECT_EQ(r.code, 2) << bad;
        EXPECT_THAT(r.err, HasSubstr("--seeds expects")) << bad;
    }
    for (const char* other : {"--seed", "--robot"}) {
        const RunResult r = run_ratslam({"demo", "--seeds", "1-2", other, "A", "--out", out.string()}, logs);
        EXPECT_EQ(r.code, 2) << other;
        EXPECT_THAT(r.err, HasSubstr(std::string("drop ") + other)) << other;
    }
    // One seed, likewise: "-1" is no seed 2^64 - 1.
    for (const char* bad : {"-1", "+1", " 1", "1x", "18446744073709551616"}) {
        const RunResult r = run_ratslam({"demo", "--seed", bad, "--out", out.string()}, logs);
        EXPECT_EQ(r.code, 2) << bad;
        EXPECT_THAT(r.err, HasSubstr("--seed expects a non-negative whole number")) << bad;
    }
    for (const char* bad : {"", "mine", "Own"}) {
        const RunResult r = run_ratslam({"demo", "--wheels", bad, "--out", out.string()}, logs);
        EXPECT_EQ(r.code, 2) << bad;
        EXPECT_THAT(r.err, HasSubstr(std::string("--wheels expects shared or own, got '") + bad + "'")) << bad;
    }
    EXPECT_FALSE(fs::exists(out));
    // A scenario of one robot has no modes to compare (its robot simulated
    // with the wheels asked for).
    const RunResult r =
        run_ratslam({"demo", "--scenario", "loop", "--seeds", "1", "--wheels", "own", "--out", out.string()}, logs);
    EXPECT_EQ(r.code, 2);
    EXPECT_THAT(r.err, HasSubstr("scenario 'loop' has no robots A and B"));
    EXPECT_FALSE(fs::exists(out / "seeds.json"));
    // Refused once the scenario is known, before anything was mapped.
    EXPECT_TRUE(fs::is_directory(out / "seed-1" / "data"));
    EXPECT_FALSE(fs::exists(out / "seed-1" / "map-single"));
    EXPECT_FALSE(fs::exists(out / "seed-1" / "map-A"));
    EXPECT_THAT(read_text(out / "seed-1" / "data" / "scenario.txt"), HasSubstr("\nA.wheels=vtrans_scale "));
}

}  // namespace
}  // namespace ratslam::tools_test
