// Bad input to `ratslam replay`: each case must fail with a non-zero exit code, an
// error on stderr that names what is wrong, and must not create any output.
#include <fstream>

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include "tool_test_util.hpp"

namespace ratslam::tools_test {
namespace {

using ::testing::AllOf;
using ::testing::AnyOf;
using ::testing::HasSubstr;

class ToolsBadInput : public ::testing::Test {
protected:
    void SetUp() override {
        fs::create_directories(work_);
        write_tiny_dataset(dataset_, kFrames);
        ASSERT_FALSE(HasFatalFailure());
    }

    // Runs `ratslam ARGS`, expecting failure with `code` (any non-zero code if 0)
    // and nothing new below the working directory, in particular no `out_`.
    RunResult run_failing(const std::vector<std::string>& args, int code = 0) {
        const std::vector<std::string> before = list_tree(work_);
        RunResult r = run_ratslam(args, t_ / "logs");
        if (code == 0) {
            EXPECT_NE(r.code, 0) << "the run should have failed; stderr: " << r.err;
        } else {
            EXPECT_EQ(r.code, code) << r.err;
        }
        EXPECT_LT(r.code, 128) << "killed by a signal: " << r.err;
        EXPECT_FALSE(fs::exists(out_)) << "a failed replay created " << out_;
        EXPECT_EQ(list_tree(work_), before) << "a failed run left files behind";
        EXPECT_FALSE(r.err.empty()) << "no error message on stderr";
        return r;
    }

    std::vector<std::string> replay(const fs::path& dataset) const {
        return {"replay", dataset.string(), "--out", out_.string(), "--no-progress"};
    }

    // Replays the dataset into WORK/good and returns its map file.
    fs::path good_map() {
        const fs::path out = work_ / "good";
        const RunResult r = run_ratslam({"replay", dataset_.string(), "--out", out.string(), "--quiet"}, t_ / "logs");
        EXPECT_EQ(r.code, 0) << r.err;
        EXPECT_TRUE(fs::is_regular_file(out / "map.rsm"));
        return out / "map.rsm";
    }

    static constexpr std::size_t kFrames = 20;
    TempDir t_;
    fs::path work_ = t_ / "work";
    fs::path dataset_ = work_ / "dataset";
    fs::path out_ = work_ / "out";
};

TEST_F(ToolsBadInput, GoodDatasetReplays) {
    // The baseline every other case breaks in one place.
    const RunResult r = run_ratslam(replay(dataset_), t_ / "logs");
    ASSERT_EQ(r.code, 0) << r.err;
    const nlohmann::json s = read_json(out_ / "summary.json");
    ASSERT_TRUE(s.is_object());
    EXPECT_EQ(s.at("frames").get<std::size_t>(), kFrames);
}

TEST_F(ToolsBadInput, MissingFrame) {
    ASSERT_TRUE(fs::remove(dataset_ / "frames" / "000005.pgm"));
    const RunResult r = run_failing(replay(dataset_));
    EXPECT_THAT(r.err, HasSubstr("000005"));
    EXPECT_THAT(r.err, HasSubstr("missing"));
}

TEST_F(ToolsBadInput, FrameOfAnotherSize) {
    // Frame 7 is only found to be wrong while replaying, after frames 0..6 were processed.
    write_pgm(dataset_ / "frames" / "000007.pgm", 32, 24, std::vector<unsigned char>(32 * 24, 128));
    const RunResult r = run_failing(replay(dataset_));
    EXPECT_THAT(r.err, HasSubstr("000007.pgm"));
    EXPECT_THAT(r.err, HasSubstr("32x24"));
}

TEST_F(ToolsBadInput, CorruptFrame) {
    write_text(dataset_ / "frames" / "000003.pgm", "P5\n64 48\n255\nshort");
    const RunResult r = run_failing(replay(dataset_));
    EXPECT_THAT(r.err, HasSubstr("000003.pgm"));
}

TEST_F(ToolsBadInput, MalformedCsvLine) {
    std::vector<std::string> lines = read_lines(dataset_ / "odometry.csv");
    ASSERT_GT(lines.size(), 11u);
    lines[10] = "0.9,abc,0";  // line 11 of the file
    std::string text;
    for (const std::string& l : lines) text += l + "\n";
    write_text(dataset_ / "odometry.csv", text);
    const RunResult r = run_failing(replay(dataset_));
    EXPECT_THAT(r.err, HasSubstr("odometry.csv"));
    EXPECT_THAT(r.err, AnyOf(HasSubstr("odometry.csv:11"), HasSubstr("line 11")));
}

TEST_F(ToolsBadInput, TooFewOdometryRows) {
    std::vector<std::string> lines = read_lines(dataset_ / "odometry.csv");
    lines.pop_back();
    std::string text;
    for (const std::string& l : lines) text += l + "\n";
    write_text(dataset_ / "odometry.csv", text);
    const RunResult r = run_failing(replay(dataset_));
    // Either the extra frame or the row count mismatch with groundtruth.csv is reported.
    EXPECT_THAT(r.err, AnyOf(HasSubstr("000019"), HasSubstr("rows")));
}

TEST_F(ToolsBadInput, NonNumericConfigValueIni) {
    std::ofstream(dataset_ / "config.ini", std::ios::app) << "pc_cell_x_size=half\n";
    const RunResult r = run_failing(replay(dataset_));
    EXPECT_THAT(r.err, HasSubstr("pc_cell_x_size"));
    EXPECT_THAT(r.err, HasSubstr((dataset_ / "config.ini").string()));
    EXPECT_THAT(r.err, HasSubstr("half"));
}

TEST_F(ToolsBadInput, NonNumericConfigValueToml) {
    const fs::path config = work_ / "bad.toml";
    write_text(config, "[ratslam]\npc_dim_xy = \"thirty\"\n");
    std::vector<std::string> args = replay(dataset_);
    args.insert(args.end(), {"--config", config.string()});
    const RunResult r = run_failing(args);
    EXPECT_THAT(r.err, HasSubstr("pc_dim_xy"));
    EXPECT_THAT(r.err, HasSubstr(config.string()));
}

TEST_F(ToolsBadInput, UnknownConfigKeyIni) {
    std::ofstream(dataset_ / "config.ini", std::ios::app) << "vt_match_treshold=0.1\n";
    const RunResult r = run_failing(replay(dataset_));
    EXPECT_THAT(r.err, HasSubstr("vt_match_treshold"));
    EXPECT_THAT(r.err, HasSubstr((dataset_ / "config.ini").string()));
}

TEST_F(ToolsBadInput, UnknownConfigKeyToml) {
    const fs::path config = work_ / "typo.toml";
    write_text(config, "[ratslam]\npc_dim_xy = 30\nexp_lopos = 20\n");
    std::vector<std::string> args = replay(dataset_);
    args.insert(args.end(), {"--config", config.string()});
    const RunResult r = run_failing(args);
    EXPECT_THAT(r.err, HasSubstr("exp_lopos"));
    EXPECT_THAT(r.err, HasSubstr(config.string()));
}

TEST_F(ToolsBadInput, MissingConfigFile) {
    std::vector<std::string> args = replay(dataset_);
    const fs::path config = work_ / "nope.toml";
    args.insert(args.end(), {"--config", config.string()});
    const RunResult r = run_failing(args);
    EXPECT_THAT(r.err, HasSubstr(config.string()));
}

// `--set KEY=VALUE` is checked as it is given: the same types and ranges as a file.
TEST_F(ToolsBadInput, BadSetting) {
    for (const char* bad : {"pc_dim_xy=abc", "pc_dim_z=3", "pc_dim_xy"}) {
        std::vector<std::string> args = replay(dataset_);
        args.insert(args.end(), {"--set", bad});
        const RunResult r = run_failing(args, 2);
        EXPECT_THAT(r.err, HasSubstr(std::string("ratslam replay: --set '") + bad + "'")) << bad;
    }
}

// A setting that contradicts another parameter is refused as the file's would be.
TEST_F(ToolsBadInput, SettingThatContradictsTheConfiguration) {
    std::vector<std::string> args = replay(dataset_);
    args.insert(args.end(), {"--set", "vt_shift_match=400"});
    const RunResult r = run_failing(args, 1);
    EXPECT_THAT(r.err, HasSubstr("vt_shift_match"));
}

TEST_F(ToolsBadInput, TruncatedMapFile) {
    const fs::path map = good_map();
    const std::string bytes = read_text(map);
    ASSERT_GT(bytes.size(), 64u);
    const fs::path truncated = work_ / "truncated.rsm";
    write_text(truncated, bytes.substr(0, bytes.size() / 2));
    std::vector<std::string> args = replay(dataset_);
    args.insert(args.end(), {"--resume", truncated.string()});
    const RunResult r = run_failing(args);
    EXPECT_THAT(r.err, HasSubstr(truncated.string()));
    EXPECT_THAT(r.err, HasSubstr("truncated"));
}

TEST_F(ToolsBadInput, CorruptedMapFile) {
    const fs::path map = good_map();
    std::string bytes = read_text(map);
    ASSERT_GT(bytes.size(), 64u);
    bytes[bytes.size() / 2] = static_cast<char>(bytes[bytes.size() / 2] ^ 0x10);  // one bit of the payload
    const fs::path corrupted = work_ / "corrupted.rsm";
    write_text(corrupted, bytes);
    std::vector<std::string> args = replay(dataset_);
    args.insert(args.end(), {"--resume", corrupted.string()});
    const RunResult r = run_failing(args);
    EXPECT_THAT(r.err, HasSubstr(corrupted.string()));
    EXPECT_THAT(r.err, HasSubstr("checksum"));
}

TEST_F(ToolsBadInput, MissingMapFile) {
    const fs::path map = work_ / "none.rsm";
    std::vector<std::string> args = replay(dataset_);
    args.insert(args.end(), {"--resume", map.string()});
    const RunResult r = run_failing(args);
    EXPECT_THAT(r.err, HasSubstr(map.string()));
}

TEST_F(ToolsBadInput, MapOfAnotherConfiguration) {
    const fs::path map = good_map();
    const fs::path config = work_ / "other.toml";
    write_text(config,
               "[ratslam]\nimage_crop_x_max = 64\nimage_crop_y_max = 48\ntemplate_x_size = 32\n"
               "template_y_size = 12\nvt_shift_match = 4\npc_dim_xy = 21\n");
    std::vector<std::string> args = replay(dataset_);
    args.insert(args.end(), {"--config", config.string(), "--resume", map.string()});
    const RunResult r = run_failing(args);
    EXPECT_THAT(r.err, HasSubstr(map.string()));
}

TEST_F(ToolsBadInput, UnknownOption) {
    std::vector<std::string> args = replay(dataset_);
    args.emplace_back("--frobnicate");
    const RunResult r = run_failing(args, 2);
    EXPECT_THAT(r.err, HasSubstr("--frobnicate"));
}

TEST_F(ToolsBadInput, OptionWithoutValue) {
    const RunResult r = run_failing({"replay", dataset_.string(), "--resume"}, 2);
    EXPECT_THAT(r.err, HasSubstr("--resume"));
}

TEST_F(ToolsBadInput, NoDatasetGiven) {
    const RunResult r = run_failing({"replay", "--out", out_.string()}, 2);
    EXPECT_THAT(r.err, HasSubstr("usage"));
}

TEST_F(ToolsBadInput, DatasetDoesNotExist) {
    const fs::path missing = work_ / "no-such-dataset";
    const RunResult r = run_failing(replay(missing));
    EXPECT_THAT(r.err, HasSubstr(missing.string()));
}

TEST_F(ToolsBadInput, UnknownCommand) {
    const RunResult r = run_failing({"frobnicate", dataset_.string()}, 2);
    EXPECT_THAT(r.err, HasSubstr("frobnicate"));
}

TEST_F(ToolsBadInput, DirectoryThatIsNotADataset) {
    fs::create_directories(work_ / "empty");
    const RunResult r = run_failing(replay(work_ / "empty"));
    EXPECT_THAT(r.err, AllOf(HasSubstr((work_ / "empty").string()), HasSubstr("odometry.csv")));
}

}  // namespace
}  // namespace ratslam::tools_test
