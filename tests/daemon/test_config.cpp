// The daemon's configuration file: the [daemon] table, io's engine tables
// beside it, and errors that name the file, the line and the key.
#include <gtest/gtest.h>

#include <array>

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

constexpr const char* kCamera = "[daemon]\nstate_directory = \"/s\"\nsource = \"camera\"\n";  // 3 lines

TEST(DaemonConfig, ReadsTheEncoderAndCompassTables) {
    TempDir dir;
    const Loaded l = load(dir, std::string(kCamera) +
                                   "[encoders]\nbackend = \"can\"\ncounts_per_revolution = 4096\nwheel_radius_m = 0.05\n"
                                   "track_width_m = 0.3\nright_reversed = true\ncan_interface = \"vcan1\"\n"
                                   "can_left_id = 0x1234\ncan_right_id = 0x1235\ncan_extended = true\n"
                                   "can_left_offset = 0\ncan_right_offset = 4\ncan_width = 4\ncan_byte_order = \"big\"\n"
                                   "can_signed = true\ncan_counter = \"delta\"\n"
                                   "[compass]\nchip = \"qmc5883l\"\ni2c_bus = \"/dev/i2c-3\"\naddress = 0x0D\n"
                                   "hard_iron_x = 0.1\nhard_iron_y = -0.25\nfusion_gain_per_s = 0.5\nz_down = true\n"
                                   "[ratslam]\npc_dim_xy = 30\n");
    ASSERT_TRUE(l.ok) << l.error;
    const EncodersConfig& e = l.config.encoders;
    EXPECT_FALSE(l.config.visual_odometry);
    EXPECT_EQ(e.backend, EncoderBackend::kCan);
    EXPECT_EQ(e.geometry.counts_per_revolution, 4096.0);
    EXPECT_EQ(e.geometry.wheel_radius_m, 0.05);
    EXPECT_EQ(e.geometry.track_width_m, 0.3);
    EXPECT_FALSE(e.geometry.left_reversed);
    EXPECT_TRUE(e.geometry.right_reversed);
    EXPECT_EQ(e.can.interface, "vcan1");
    EXPECT_EQ(e.can.left.id, 0x1234u);
    EXPECT_EQ(e.can.right.id, 0x1235u);
    EXPECT_EQ(e.can.right.offset, 4u);
    for (const drivers::CanCounterField* f : {&e.can.left, &e.can.right}) {
        EXPECT_TRUE(f->extended);
        EXPECT_EQ(f->width, 4u);
        EXPECT_TRUE(f->big_endian);
        EXPECT_TRUE(f->is_signed);
        EXPECT_TRUE(f->is_delta);
    }
    const CompassConfig& c = l.config.compass;
    EXPECT_TRUE(c.enabled);
    EXPECT_EQ(c.chip, drivers::CompassChip::kQmc5883l);
    EXPECT_EQ(c.i2c_bus, "/dev/i2c-3");
    EXPECT_EQ(c.hard_iron.x, 0.1);
    EXPECT_EQ(c.hard_iron.y, -0.25);
    EXPECT_EQ(c.fusion_gain_per_s, 0.5);
    EXPECT_TRUE(c.z_down);
    EXPECT_EQ(l.config.engine.params.pc.pc_dim_xy, 30);  // the engine parser skipped both tables
}

TEST(DaemonConfig, GpioEncodersWithTheirLines) {
    TempDir dir;
    const Loaded l = load(dir, std::string(kCamera) +
                                   "[encoders]\nbackend = \"gpiod\"\ncounts_per_revolution = 1440\nwheel_radius_m = 0.035\n"
                                   "track_width_m = 0.18\ngpio_chip = \"gpiochip4\"\ngpio_lines = [5, 6, 12, 13]\n");
    ASSERT_TRUE(l.ok) << l.error;
    EXPECT_EQ(l.config.encoders.backend, EncoderBackend::kGpiod);
    EXPECT_EQ(l.config.encoders.gpio.chip, "gpiochip4");
    EXPECT_EQ(l.config.encoders.gpio.offsets, (std::array<unsigned, 4>{5, 6, 12, 13}));
    EXPECT_FALSE(l.config.compass.enabled);
}

// Line 5 of each case is the key at fault.
TEST(DaemonConfig, InvalidEncoderAndCompassValuesAreRefusedWithTheirKey) {
    TempDir dir;
    const struct {
        const char* table;
        const char* line;
        const char* key;
    } cases[] = {{"encoders", "backend = \"spi\"", "backend"},
                 {"encoders", "counts_per_revolution = 0", "counts_per_revolution"},
                 {"encoders", "wheel_radius_m = -0.1", "wheel_radius_m"},
                 {"encoders", "track_width_m = \"wide\"", "track_width_m"},
                 {"encoders", "left_reversed = 1", "left_reversed"},
                 {"encoders", "gpio_lines = [17, 18, 22]", "gpio_lines"},
                 {"encoders", "gpio_lines = [17, 18, 22, -1]", "gpio_lines"},
                 {"encoders", "can_width = 5", "can_width"},
                 {"encoders", "can_left_offset = 8", "can_left_offset"},
                 {"encoders", "can_byte_order = \"middle\"", "can_byte_order"},
                 {"encoders", "can_counter = \"total\"", "can_counter"},
                 {"encoders", "wheel_diameter = 0.1", "wheel_diameter"},
                 {"compass", "chip = \"ak8975\"", "chip"},
                 {"compass", "fusion_gain_per_s = -1", "fusion_gain_per_s"},
                 {"compass", "hard_iron_x = \"east\"", "hard_iron_x"},
                 {"compass", "z_down = \"yes\"", "z_down"},
                 {"compass", "address = 0x100", "address"},
                 {"compass", "declination = 2", "declination"}};
    for (const auto& c : cases) {
        const Loaded l = load(dir, std::string(kCamera) + "[" + c.table + "]\n" + c.line + "\n");
        ASSERT_FALSE(l.ok) << c.line;
        EXPECT_NE(l.error.find(std::string(":5: key '") + c.key + "'"), std::string::npos) << c.line << ": " << l.error;
    }
}

TEST(DaemonConfig, RulesBetweenTheSourceTheOdometryAndTheTablesNameTheKey) {
    TempDir dir;
    const std::string wheels =
        "[encoders]\nbackend = \"gpiod\"\ncounts_per_revolution = 1440\nwheel_radius_m = 0.035\ntrack_width_m = 0.18\n";
    const std::string can =  // lines 4 to 8
        "[encoders]\nbackend = \"can\"\ncounts_per_revolution = 1440\nwheel_radius_m = 0.035\ntrack_width_m = 0.18\n";
    const struct {
        std::string text;
        const char* expected;
    } cases[] = {
        {"[daemon]\nstate_directory = \"/s\"\nsource = \"sim\"\n" + wheels, ":5: key 'backend': encoders are read with source = \"camera\" only"},
        {std::string(kCamera) + "odometry = \"visual\"\n" + wheels, ":4: key 'odometry': \"visual\" while [encoders]"},
        {std::string(kCamera) + "odometry = \"wheel\"\n", ":4: key 'odometry': \"wheel\" with a camera needs [encoders]"},
        {"[daemon]\nstate_directory = \"/s\"\nsource = \"sim\"\n[compass]\nchip = \"hmc5883l\"\n",
         ":5: key 'chip': a compass is read with source = \"camera\" only"},
        {std::string(kCamera) + "[encoders]\nbackend = \"gpiod\"\ncounts_per_revolution = 1440\ntrack_width_m = 0.2\n",
         ":4: key 'wheel_radius_m': required in table [encoders] with backend = \"gpiod\""},
        {std::string(kCamera) + can, "key 'can_left_id': required in table [encoders] with backend = \"can\""},
        {std::string(kCamera) + can + "can_left_id = 0x800\ncan_right_id = 1\n",
         ":9: key 'can_left_id': id 2048 exceeds 11"},
        {std::string(kCamera) + can + "can_left_id = 1\ncan_right_id = 2\ncan_right_offset = 6\ncan_width = 4\n",
         ":11: key 'can_right_offset': offset 6 + can_width 4 exceeds the 8-byte payload"},
        {std::string(kCamera) + wheels + "[compass]\nchip = \"qmc5883l\"\naddress = 0x1E\n",
         ":11: key 'address': the QMC5883L answers at 0x0D only"},
    };
    for (const auto& c : cases) {
        const Loaded l = load(dir, c.text);
        ASSERT_FALSE(l.ok) << c.text;
        EXPECT_NE(l.error.find(c.expected), std::string::npos) << c.text << "\n-> " << l.error;
    }
}

TEST(DaemonConfig, ACameraWithoutEncodersMapsWithVisualOdometryUnlessToldOtherwise) {
    TempDir dir;
    const Loaded l = load(dir, kCamera);
    ASSERT_TRUE(l.ok) << l.error;
    EXPECT_TRUE(l.config.visual_odometry);
    EXPECT_EQ(l.config.encoders.backend, EncoderBackend::kNone);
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
    EXPECT_FALSE(c.visual_odometry);
    EXPECT_EQ(c.encoders.backend, EncoderBackend::kGpiod);
    EXPECT_TRUE(c.compass.enabled);
}

TEST(DaemonConfig, TheFleetTableIsReadAndItsRulesChecked) {
    TempDir dir;
    const std::string head = "[daemon]\nstate_directory = \"/s\"\nsource = \"sim\"\n";
    Loaded l = load(dir, head + "[fleet]\nenabled = true\nport = 5000\nmulticast = false\n"
                                "peers = [\"127.0.0.1:5001\", \"10.0.0.2:5000\"]\nkey_file = \"/etc/k\"\n"
                                "merge_matches = 3\nconfirm_m = 2.5\nconfirm_gap_m = 0.5\nrate_bytes_per_s = 50000\n"
                                "max_peers = 4\nconfirm_compass_m = 1.5\nmerge_compass_deg = 30\n"
                                "multicast_interface = \"wlan0\"\nlook_back_per_tick = 0\n"
                                "evidence_templates_per_frame = 0\n");
    ASSERT_TRUE(l.ok) << l.error;
    const FleetConfig& f = l.config.fleet;
    EXPECT_EQ(f.look_back_per_tick, 0);
    EXPECT_EQ(f.evidence_templates_per_frame, 0);
    EXPECT_EQ(f.multicast_interface, "wlan0");
    EXPECT_TRUE(f.enabled);
    EXPECT_EQ(f.port, 5000);
    EXPECT_FALSE(f.multicast);
    EXPECT_EQ(f.peers, (std::vector<std::string>{"127.0.0.1:5001", "10.0.0.2:5000"}));
    EXPECT_EQ(f.key_file, "/etc/k");
    EXPECT_EQ(f.merge_matches, 3);
    EXPECT_EQ(f.confirm_m, 2.5);
    EXPECT_EQ(f.confirm_gap_m, 0.5);
    EXPECT_EQ(f.confirm_compass_m, 1.5);
    EXPECT_EQ(f.merge_compass_deg, 30.0);
    EXPECT_EQ(f.rate_bytes_per_s, 50000.0);
    EXPECT_EQ(f.max_peers, 4);
    // Off by default; the engine's tables are unaffected by [fleet].
    l = load(dir, head);
    ASSERT_TRUE(l.ok) << l.error;
    EXPECT_FALSE(l.config.fleet.enabled);
    EXPECT_EQ(l.config.fleet.multicast_interface, "0.0.0.0");
    EXPECT_EQ(l.config.fleet.confirm_m, 5.0);
    EXPECT_EQ(l.config.fleet.confirm_gap_m, 1.0);
    EXPECT_EQ(l.config.fleet.confirm_compass_m, 2.0);
    EXPECT_EQ(l.config.fleet.merge_compass_deg, 45.0);
    EXPECT_EQ(l.config.fleet.look_back_per_tick, 4);
    EXPECT_EQ(l.config.fleet.evidence_templates_per_frame, 20000);

    const struct {
        const char* table;
        const char* key;
        const char* says;
    } cases[] = {
        {"enabled = true\n", "key_file", "exactly one of key_file and key_credential"},
        {"enabled = true\nkey_file = \"/k\"\nkey_credential = \"k\"\n", "key_file", "exactly one"},
        {"enabled = true\nkey_file = \"/k\"\nmulticast = false\n", "peers", "peers must be listed"},
        {"port = 0\n", "port", ""},
        {"peers = [5]\n", "peers", "a.b.c.d:port"},
        {"confirm_m = -1\n", "confirm_m", ""},
        {"confirm_gap_m = -0.5\n", "confirm_gap_m", ""},
        {"merge_matches = 0\n", "merge_matches", ""},
        {"confirm_compass_m = -1\n", "confirm_compass_m", ""},
        {"merge_compass_deg = 181\n", "merge_compass_deg", "degrees in 0..180"},
        {"merge_compass_deg = -1\n", "merge_compass_deg", ""},
        {"look_back_per_tick = -1\n", "look_back_per_tick", ""},
        {"evidence_templates_per_frame = -1\n", "evidence_templates_per_frame", ""},
        {"key = \"00\"\n", "key", "unknown key in table [fleet]"},
    };
    for (const auto& c : cases) {
        l = load(dir, head + "[fleet]\n" + c.table);
        ASSERT_FALSE(l.ok) << c.table;
        EXPECT_NE(l.error.find(std::string("key '") + c.key + "'"), std::string::npos) << c.table << ": " << l.error;
        EXPECT_NE(l.error.find(c.says), std::string::npos) << c.table << ": " << l.error;
    }
}

}  // namespace
}  // namespace ratslam::daemon
