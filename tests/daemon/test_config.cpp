// The daemon's configuration file: the [daemon] table, io's engine tables
// beside it, and errors that name the file, the line and the key.
#include <gtest/gtest.h>

#include "daemon_config.hpp"
#include "daemon_harness.hpp"

namespace ratslam::daemon {
namespace {

using daemon_test::TempDir;
using daemon_test::write_text;

struct Loaded {
    bool ok = false;
    DaemonConfig config;
    std::string error;
};

Loaded load(const TempDir& dir, const std::string& text) {
    const auto file = dir / "ratslamd.toml";
    write_text(file, text);
    Loaded l;
    l.ok = load_daemon_config(file.string(), l.config, l.error);
    return l;
}

TEST(DaemonConfig, ReadsTheDaemonTableAndTheEngineTables) {
    TempDir dir;
    const Loaded l = load(dir,
                          "[daemon]\nstate_directory = \"/var/lib/ratslamd\"\nsnapshot_interval_s = 30\n"
                          "robot_id = 7\nsource = \"sim\"\nscenario = \"loop\"\nrate = 0.5\nodometry = \"visual\"\n"
                          "[ratslam]\nvt_max_templates = 123\nexp_max_experiences = 456\n");
    ASSERT_TRUE(l.ok) << l.error;
    EXPECT_EQ(l.config.state_directory, "/var/lib/ratslamd");
    EXPECT_EQ(l.config.snapshot_interval_s, 30.0);
    EXPECT_EQ(l.config.robot_id, 7);
    EXPECT_EQ(l.config.source, SourceKind::kSim);
    EXPECT_EQ(l.config.rate, 0.5);
    EXPECT_TRUE(l.config.visual_odometry);
    EXPECT_EQ(l.config.engine.params.lv.vt_max_templates, 123u);
    EXPECT_EQ(l.config.engine.params.em.exp_max_experiences, 456u);
}

TEST(DaemonConfig, UnknownDaemonKeyNamesFileLineAndKey) {
    TempDir dir;
    const Loaded l = load(dir, "[daemon]\nstate_directory = \"/s\"\nsource = \"sim\"\nsnapshot_intervl_s = 3\n");
    ASSERT_FALSE(l.ok);
    EXPECT_NE(l.error.find("ratslamd.toml:4: key 'snapshot_intervl_s'"), std::string::npos) << l.error;
    EXPECT_NE(l.error.find("unknown"), std::string::npos) << l.error;
}

TEST(DaemonConfig, InvalidValuesAreRefusedWithTheirKey) {
    TempDir dir;
    const struct {
        const char* line;
        const char* key;
    } cases[] = {{"snapshot_interval_s = 0", "snapshot_interval_s"},
                 {"snapshot_interval_s = \"often\"", "snapshot_interval_s"},
                 {"robot_id = 70000", "robot_id"},
                 {"source = \"radio\"", "source"},
                 {"rate = -1", "rate"},
                 {"camera_format = \"RGB3\"", "camera_format"},
                 {"odometry = \"gps\"", "odometry"}};
    for (const auto& c : cases) {
        const Loaded l = load(dir, std::string("[daemon]\nstate_directory = \"/s\"\nseed = 1\n") + c.line + "\n");
        ASSERT_FALSE(l.ok) << c.line;
        EXPECT_NE(l.error.find(std::string(":4: key '") + c.key + "'"), std::string::npos) << l.error;
    }
}

TEST(DaemonConfig, RequiredKeysAreNamed) {
    TempDir dir;
    Loaded l = load(dir, "[daemon]\nsource = \"sim\"\n");
    ASSERT_FALSE(l.ok);
    EXPECT_NE(l.error.find("key 'state_directory': required"), std::string::npos) << l.error;
    l = load(dir, "[daemon]\nstate_directory = \"/s\"\nsource = \"dataset\"\n");
    ASSERT_FALSE(l.ok);
    EXPECT_NE(l.error.find("key 'dataset': required"), std::string::npos) << l.error;
    l = load(dir, "[ratslam]\npc_dim_xy = 30\n");
    ASSERT_FALSE(l.ok);
    EXPECT_NE(l.error.find("no [daemon] table"), std::string::npos) << l.error;
}

// The engine parser sees the file with the [daemon] table blanked, so its
// errors still point at the right line.
TEST(DaemonConfig, EngineKeyErrorsKeepTheirLineNumbers) {
    TempDir dir;
    const Loaded l = load(dir, "[daemon]\nstate_directory = \"/s\"\nsource = \"sim\"\n\n[ratslam]\npc_dim_xy = 30\nbogus_key = 1\n");
    ASSERT_FALSE(l.ok);
    EXPECT_NE(l.error.find("ratslamd.toml:7: unknown key 'bogus_key'"), std::string::npos) << l.error;
}

TEST(DaemonConfig, EngineTablesBeforeTheDaemonTableAreRead) {
    TempDir dir;
    const Loaded l = load(dir, "[ratslam]\npc_dim_xy = 31\n[daemon]\nstate_directory = \"/s\"\nsource = \"sim\"\n");
    ASSERT_TRUE(l.ok) << l.error;
    EXPECT_EQ(l.config.engine.params.pc.pc_dim_xy, 31);
}

TEST(DaemonConfig, TomlSyntaxErrorNamesFileAndLine) {
    TempDir dir;
    const Loaded l = load(dir, "[daemon]\nstate_directory = \"/s\nsource = \"sim\"\n");
    ASSERT_FALSE(l.ok);
    EXPECT_NE(l.error.find("ratslamd.toml:2"), std::string::npos) << l.error;
}

TEST(DaemonExecutable, BadConfigExitsNonZeroWithAnErrorPriorityLine) {
    TempDir dir;
    write_text(dir / "bad.toml", "[daemon]\nstate_directory = \"" + (dir / "state").string() + "\"\nfrobnicate = 1\n");
    const int code = daemon_test::run_daemon(dir / "bad.toml", dir / "stderr.txt");
    const std::string err = daemon_test::read_text(dir / "stderr.txt");
    EXPECT_EQ(code, 1) << err;
    EXPECT_EQ(err.rfind("<3>", 0), 0u) << err;
    EXPECT_NE(err.find("bad.toml:3: key 'frobnicate'"), std::string::npos) << err;
    EXPECT_FALSE(std::filesystem::exists(dir / "state"));  // nothing was created
}

TEST(DaemonExecutable, ASourceThatCannotBeOpenedIsNamedWithItsKey) {
    TempDir dir;
    write_text(dir / "c.toml", "[daemon]\nstate_directory = \"" + (dir / "state").string() +
                                   "\"\nsource = \"dataset\"\ndataset = \"/nonexistent/recording\"\n");
    const int code = daemon_test::run_daemon(dir / "c.toml", dir / "stderr.txt");
    const std::string err = daemon_test::read_text(dir / "stderr.txt");
    EXPECT_EQ(code, 1) << err;
    EXPECT_NE(err.find("<3>ratslamd: " + (dir / "c.toml").string() + ": key 'dataset': "), std::string::npos) << err;
    EXPECT_NE(err.find("/nonexistent/recording"), std::string::npos) << err;
}

TEST(DaemonExecutable, EngineParametersThatDoNotFitTheImagesAreRefused) {
    TempDir dir;
    // The simulator's 64x48 frames with the default 60-wide templates.
    write_text(dir / "c.toml", "[daemon]\nstate_directory = \"" + (dir / "state").string() +
                                   "\"\nsource = \"sim\"\nrate = 0\n");
    const int code = daemon_test::run_daemon(dir / "c.toml", dir / "stderr.txt");
    const std::string err = daemon_test::read_text(dir / "stderr.txt");
    EXPECT_EQ(code, 1) << err;
    EXPECT_NE(err.find("<3>"), std::string::npos) << err;
    EXPECT_NE(err.find("c.toml: key '"), std::string::npos) << err;
}

}  // namespace
}  // namespace ratslam::daemon

namespace ratslam::daemon {
namespace {

// The example shipped beside the unit must stay a valid configuration.
TEST(DaemonConfig, TheExampleConfigurationLoads) {
    DaemonConfig c;
    std::string error;
    ASSERT_TRUE(load_daemon_config(RATSLAM_SOURCE_DIR "/systemd/ratslamd.toml", c, error)) << error;
    EXPECT_EQ(c.state_directory, "/var/lib/ratslamd");
    EXPECT_EQ(c.source, SourceKind::kCamera);
    EXPECT_EQ(c.snapshots_kept, 3);
}

}  // namespace
}  // namespace ratslam::daemon
