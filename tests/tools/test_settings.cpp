// `--set KEY=VALUE` on the command line of replay, fleet, merge and demo: a
// configuration key over the dataset's configuration, recorded in the run's
// effective config.toml.
#include <string>
#include <utility>
#include <vector>

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include "tool_test_util.hpp"

namespace ratslam::tools_test {
namespace {

using ::testing::HasSubstr;

// The lines of a config.toml that differ from another's.
std::vector<std::string> changed_lines(const fs::path& config, const fs::path& base) {
    const std::vector<std::string> a = read_lines(config), b = read_lines(base);
    std::vector<std::string> out;
    for (std::size_t i = 0; i < a.size(); ++i)
        if (i >= b.size() || a[i] != b[i]) out.push_back(a[i]);
    if (b.size() > a.size()) out.push_back("(lines missing)");
    return out;
}

TEST(ToolsSettings, ReplayTakesAKeyOverTheDatasetsConfigurationAndRecordsIt) {
    TempDir t;
    const fs::path logs = t / "logs";
    const fs::path dataset = simulate_loop(t / "sim", 1);
    ASSERT_FALSE(dataset.empty());
    RunResult r = run_ratslam({"replay", dataset.string(), "--out", (t / "plain").string(), "--quiet"}, logs);
    ASSERT_EQ(r.code, 0) << r.err;
    // Given twice, the last one wins; the rest is the dataset's config.ini.
    r = run_ratslam({"replay", dataset.string(), "--out", (t / "set").string(), "--quiet", "--set",
                     "exp_settle_frames=3", "--set", "exp_settle_frames=0"},
                    logs);
    ASSERT_EQ(r.code, 0) << r.err;
    EXPECT_EQ(changed_lines(t / "set" / "config.toml", t / "plain" / "config.toml"),
              std::vector<std::string>{"exp_settle_frames = 0"});
    // It reached the engine: the switches are made at the first match, so the map differs.
    EXPECT_NE(read_text(t / "set" / "experiences.csv"), read_text(t / "plain" / "experiences.csv"));
    // And it is applied over an explicit --config file too.
    r = run_ratslam({"replay", dataset.string(), "--config", (t / "plain" / "config.toml").string(), "--out",
                     (t / "both").string(), "--quiet", "--set", "exp_settle_frames=0"},
                    logs);
    ASSERT_EQ(r.code, 0) << r.err;
    EXPECT_EQ(read_text(t / "both" / "config.toml"), read_text(t / "set" / "config.toml"));
    EXPECT_EQ(read_text(t / "both" / "experiences.csv"), read_text(t / "set" / "experiences.csv"));
}

TEST(ToolsSettings, FleetMergeAndDemoTakeThemToo) {
    TempDir t;
    const fs::path logs = t / "logs";
    RunResult r = run_ratslam({"sim", "lab", "--out", (t / "sim").string(), "--seed", "1"}, logs);
    ASSERT_EQ(r.code, 0) << r.err;
    r = run_ratslam({"fleet", (t / "sim" / "A").string(), (t / "sim" / "B").string(), "--out", (t / "fleet").string(),
                     "--quiet", "--set", "exp_settle_frames=0"},
                    logs);
    ASSERT_EQ(r.code, 0) << r.err;
    for (const char* robot : {"A", "B"})
        EXPECT_THAT(read_text(t / "fleet" / robot / "config.toml"), HasSubstr("\nexp_settle_frames = 0\n")) << robot;
    // Checked before anything runs: nothing is written.
    const std::string bad = "exp_settle_frames=soon", out = (t / "bad").string();
    const std::pair<std::string, std::vector<std::string>> runs[] = {
        {"fleet", {"fleet", (t / "sim" / "A").string(), (t / "sim" / "B").string(), "--out", out, "--set", bad}},
        {"merge", {"merge", (t / "fleet" / "A" / "map.rsm").string(), (t / "fleet" / "B" / "map.rsm").string(), "-o",
                   out + "/AB.rsm", "--set", bad}},
        {"demo", {"demo", "--out", out, "--set", bad}}};
    for (const auto& [tool, args] : runs) {
        r = run_ratslam(args, logs);
        EXPECT_EQ(r.code, 2) << tool << ": " << r.err;
        EXPECT_THAT(r.err, HasSubstr("ratslam " + tool + ": --set '" + bad + "': key 'exp_settle_frames'"));
        EXPECT_FALSE(fs::exists(t / "bad")) << tool;
    }
}

}  // namespace
}  // namespace ratslam::tools_test
