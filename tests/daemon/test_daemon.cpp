// ratslamd as systemd runs it: notifications, stopping, being killed and
// restarted, and a damaged snapshot on the way. The daemon replays the
// simulator's loop scenario (1276 frames of 64x48). Timeouts are generous and
// only keep a broken daemon from hanging the test; nothing asserts on timing.
#include <gtest/gtest.h>

#include <signal.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdint>
#include <memory>
#include <random>
#include <string>
#include <thread>
#include <vector>

#include "daemon_config.hpp"
#include "daemon_harness.hpp"
#include "ratslam/engine.hpp"
#include "ratslam/map_file.hpp"
#include "snapshots.hpp"

namespace ratslam::daemon {
namespace {

namespace fs = std::filesystem;
using daemon_test::DaemonProcess;
using daemon_test::NotifySocket;
using daemon_test::read_text;
using daemon_test::TempDir;
using daemon_test::write_text;

constexpr int kHang = 300000;  // ms: only so a broken daemon cannot hang the suite

bool starts_with(const std::string& s, const char* prefix) { return s.rfind(prefix, 0) == 0; }

// Waits for a message starting with `prefix`; every message seen is appended to `seen`.
bool wait_for(NotifySocket& socket, const char* prefix, std::vector<std::string>& seen) {
    for (int waited = 0; waited < kHang; waited += 100) {
        const std::string m = socket.receive(100);
        if (m.empty()) continue;
        seen.push_back(m);
        if (starts_with(m, prefix)) return true;
    }
    return false;
}

// Every message until the daemon has ended and the socket is drained.
void drain(NotifySocket& socket, DaemonProcess& daemon, std::vector<std::string>& seen) {
    for (int waited = 0; waited < kHang; waited += 100) {
        const std::string m = socket.receive(100);
        if (!m.empty()) seen.push_back(m);
        else if (!daemon.running()) return;
    }
}

std::uint64_t status_frames(const std::string& status) {
    return std::stoull(status.substr(std::string("STATUS=frames ").size()));
}

struct Snapshot {
    std::string name;
    MapInfo info;
    std::shared_ptr<Engine> engine;  // the snapshot decoded into the configuration's robot
};

// The newest snapshot, checked to decode into a robot of the configuration's parameters.
Snapshot newest_snapshot(const fs::path& config, const fs::path& state) {
    Snapshot s;
    const std::vector<std::string> names = list_snapshots(state.string());
    if (names.empty()) return s;
    s.name = names.front();
    DaemonConfig c;
    std::string error;
    EXPECT_TRUE(load_daemon_config(config.string(), c, error)) << error;
    const std::string bytes = read_text(state / s.name);
    const auto* data = reinterpret_cast<const std::uint8_t*>(bytes.data());
    EXPECT_TRUE(read_map_info(data, bytes.size(), s.info, error)) << s.name << ": " << error;
    s.engine = std::make_shared<Engine>(c.engine.params, c.robot_id, s.info.image_width, s.info.image_height);
    EXPECT_TRUE(decode_map(data, bytes.size(), s.engine->robot(), s.info.image_width, s.info.image_height, error))
        << s.name << ": " << error;
    std::uint64_t named_frames = 0;
    EXPECT_TRUE(parse_snapshot_name(s.name, named_frames));
    EXPECT_EQ(named_frames, s.info.frames) << s.name;
    EXPECT_EQ(s.engine->robot().counters().frames, s.info.frames) << s.name;
    return s;
}

std::string restored_line(const Snapshot& s) {
    return "<6>ratslamd: restored " + s.name + ": " + std::to_string(s.info.frames) + " frames, " +
           std::to_string(s.info.templates) + " templates, " + std::to_string(s.info.experiences) + " experiences";
}

TEST(Daemon, NotifiesReadyStatusWatchdogAndStopping) {
    TempDir dir;
    write_text(dir / "c.toml", daemon_test::sim_config(dir / "state", 0, 0.2));
    NotifySocket socket(dir / "notify");
    DaemonProcess daemon(dir / "c.toml", dir / "stderr.txt",
                         {{"NOTIFY_SOCKET", socket.path()}, {"WATCHDOG_USEC", "100000"}});
    std::vector<std::string> seen;
    drain(socket, daemon, seen);
    ASSERT_EQ(daemon.wait(kHang), 0) << read_text(dir / "stderr.txt");
    ASSERT_FALSE(seen.empty());
    EXPECT_EQ(seen.front(), "READY=1");
    EXPECT_EQ(seen.back(), "STOPPING=1");
    int statuses = 0, pings = 0;
    for (const std::string& m : seen) {
        statuses += starts_with(m, "STATUS=frames ");
        pings += m == "WATCHDOG=1";
    }
    EXPECT_GE(statuses, 1);
    EXPECT_GE(pings, 1);
    // The last status, sent at the end, counts every frame.
    const std::string last_status = seen[seen.size() - 2];
    ASSERT_TRUE(starts_with(last_status, "STATUS=frames 1276, templates ")) << last_status;
    EXPECT_NE(last_status.find(", dropped 0"), std::string::npos) << last_status;
}

// A source that stalls (the next frame due in days) gets no pings, so systemd
// would restart the daemon; the status messages go on.
TEST(Daemon, NoWatchdogPingWithoutProgress) {
    TempDir dir;
    write_text(dir / "c.toml", daemon_test::sim_config(dir / "state", 1e-6, 0.2));
    NotifySocket socket(dir / "notify");
    DaemonProcess daemon(dir / "c.toml", dir / "stderr.txt",
                         {{"NOTIFY_SOCKET", socket.path()}, {"WATCHDOG_USEC", "100000"}});
    std::vector<std::string> seen;
    ASSERT_TRUE(wait_for(socket, "READY=1", seen));
    // The first two frames are due at once (the first has no interval before
    // it); from then on the count stands still.
    std::uint64_t last_frames = 0;
    int same = 0, pings_while_still = 0;
    while (same < 10) {
        const std::string m = socket.receive(kHang);
        ASSERT_FALSE(m.empty()) << read_text(dir / "stderr.txt");
        if (starts_with(m, "STATUS=")) {
            const std::uint64_t f = status_frames(m);
            same = f == last_frames ? same + 1 : 0;
            last_frames = f;
        }
        // A ping after the second status with the same count would be a ping without progress.
        if (m == "WATCHDOG=1" && same >= 1) ++pings_while_still;
    }
    EXPECT_EQ(last_frames, 2u);
    EXPECT_EQ(pings_while_still, 0);
    daemon.signal(SIGTERM);
    EXPECT_EQ(daemon.wait(kHang), 0);
}

TEST(Daemon, SigtermWritesAFinalSnapshotAndExitsZero) {
    TempDir dir;
    write_text(dir / "c.toml", daemon_test::sim_config(dir / "state", 1.0, 3600));
    NotifySocket socket(dir / "notify");
    DaemonProcess daemon(dir / "c.toml", dir / "stderr.txt", {{"NOTIFY_SOCKET", socket.path()}});
    std::vector<std::string> seen;
    ASSERT_TRUE(wait_for(socket, "READY=1", seen));
    std::uint64_t reported = 0;
    while (reported < 3) {
        ASSERT_TRUE(wait_for(socket, "STATUS=", seen)) << read_text(dir / "stderr.txt");
        reported = status_frames(seen.back());
    }
    EXPECT_TRUE(list_snapshots((dir / "state").string()).empty());  // the interval is an hour
    daemon.signal(SIGTERM);
    ASSERT_EQ(daemon.wait(kHang), 0) << read_text(dir / "stderr.txt");
    const Snapshot s = newest_snapshot(dir / "c.toml", dir / "state");
    ASSERT_FALSE(s.name.empty());
    EXPECT_GE(s.info.frames, reported);
    EXPECT_NE(read_text(dir / "stderr.txt").find("snapshot (stop) " + s.name), std::string::npos);
    for (const std::string& m : seen) EXPECT_NE(m, "WATCHDOG=1");  // no $WATCHDOG_USEC, no pings
}

// odometry = "visual" with a recording: the camera moves the robot and the
// recording's compass heads the templates, as `ratslam replay --odometry
// visual` does.
TEST(Daemon, ARecordingOnVisualOdometryKeepsItsCompassInTheTemplates) {
    TempDir dir;
    std::string config = daemon_test::sim_config(dir / "state", 0, 3600);
    config.insert(config.find("[ratslam]"), "odometry = \"visual\"\n");
    write_text(dir / "c.toml", config);
    ASSERT_EQ(daemon_test::run_daemon(dir / "c.toml", dir / "stderr.txt"), 0) << read_text(dir / "stderr.txt");
    EXPECT_NE(read_text(dir / "stderr.txt").find("visual odometry, the recording's compass (if any) heading the templates"),
              std::string::npos)
        << read_text(dir / "stderr.txt");
    const Snapshot s = newest_snapshot(dir / "c.toml", dir / "state");
    ASSERT_FALSE(s.name.empty());
    const TemplateStore& templates = s.engine->map().templates();
    ASSERT_GT(templates.size(), 10u);
    for (std::uint32_t k = 0; k < templates.size(); ++k)
        EXPECT_TRUE(std::isfinite(templates.info(k).compass)) << "template " << k;
    // The camera, not the recorded wheels, moved it: the wheels' map differs.
    write_text(dir / "wheels.toml", daemon_test::sim_config(dir / "wheels", 0, 3600));
    ASSERT_EQ(daemon_test::run_daemon(dir / "wheels.toml", dir / "wheels.txt"), 0) << read_text(dir / "wheels.txt");
    const Snapshot w = newest_snapshot(dir / "wheels.toml", dir / "wheels");
    ASSERT_FALSE(w.name.empty());
    EXPECT_NE(read_text(dir / "wheels" / w.name), read_text(dir / "state" / s.name));
}

// A recording of a robot that drives `moving` frames (a texture that changes
// with every frame: a template, an experience and a link each), then stands
// `standing` frames (the last image again, no motion), ten frames a second.
void write_standing_recording(const fs::path& dir, int moving, int standing) {
    constexpr int kW = 64, kH = 48;
    fs::create_directories(dir / "frames");
    std::string odometry = "t,vtrans,vrot\n";
    std::vector<char> px(kW * kH);
    for (int i = 0; i < moving + standing; ++i) {
        const int shown = std::min(i, moving - 1);
        for (int r = 0; r < kH; ++r)
            for (int c = 0; c < kW; ++c)
                px[static_cast<std::size_t>(r * kW + c)] =
                    static_cast<char>((c * 7 + r * 13 + shown * 5 + ((c * r) % 17) * 3) & 0xff);
        char name[32];
        std::snprintf(name, sizeof name, "%06d.pgm", i);
        write_text(dir / "frames" / name, "P5\n64 48\n255\n" + std::string(px.data(), px.size()));
        const bool moves = i > 0 && i < moving;
        char row[64];
        std::snprintf(row, sizeof row, "%.1f,%s\n", 0.1 * i, moves ? "0.5,0.1" : "0,0");
        odometry += row;
    }
    write_text(dir / "odometry.csv", odometry);
}

std::string dataset_config(const fs::path& state, const fs::path& dataset) {
    return "[daemon]\nstate_directory = \"" + state.string() + "\"\nsnapshot_interval_s = 3600\nsource = \"dataset\"\n" +
           "dataset = \"" + dataset.string() + "\"\nrate = 0\n\n[ratslam]\ntemplate_x_size = 32\n" +
           "template_y_size = 12\nvt_shift_match = 4\nvt_step_match = 1\nvt_match_threshold = 0.06\npc_dim_xy = 30\n";
}

std::size_t occurrences(const std::string& text, const std::string& what) {
    std::size_t n = 0;
    for (std::size_t at = text.find(what); at != std::string::npos; at = text.find(what, at + 1)) ++n;
    return n;
}

// The daemon's log of a recording that drives `moving` frames and stands
// `standing` (write_standing_recording), replayed start to end.
std::string log_of_recording(const TempDir& dir, const std::string& name, int moving, int standing) {
    write_standing_recording(dir / name, moving, standing);
    write_text(dir / (name + ".toml"), dataset_config(dir / (name + "-state"), dir / name));
    const fs::path log = dir / (name + ".txt");
    EXPECT_EQ(daemon_test::run_daemon(dir / (name + ".toml"), log), 0) << read_text(log);
    return read_text(log);
}

// Standing still, the robot's map is solved between frames, once (nothing
// changes it while it stands), and logged; the end of the recording then
// has nothing to solve. A recording that ends moving is solved at its end,
// as `ratslam replay` solves it.
TEST(Daemon, StandingStillItSolvesItsMapOnceAndAtTheEndOfARecordingIfNotSolvedThere) {
    TempDir dir;
    const std::string standing = log_of_recording(dir, "standing", 40, 30);
    EXPECT_EQ(occurrences(standing, "map solved at rest (standing still 1."), 1u) << standing;
    EXPECT_EQ(occurrences(standing, "map solved"), 1u) << standing;
    EXPECT_NE(standing.find("Gauss-Newton steps"), std::string::npos) << standing;

    const std::string moving = log_of_recording(dir, "moving", 40, 0);
    EXPECT_EQ(occurrences(moving, "map solved at the end of the recording"), 1u) << moving;
    EXPECT_EQ(occurrences(moving, "map solved"), 1u) << moving;
}

// Runs the whole recording without interruption; the final snapshot's bytes.
std::string uninterrupted_final_map(const TempDir& dir) {
    write_text(dir / "whole.toml", daemon_test::sim_config(dir / "whole", 0, 0.2));
    EXPECT_EQ(daemon_test::run_daemon(dir / "whole.toml", dir / "whole.txt"), 0) << read_text(dir / "whole.txt");
    const Snapshot s = newest_snapshot(dir / "whole.toml", dir / "whole");
    EXPECT_EQ(s.info.frames, 1276u);
    return read_text(dir / "whole" / s.name);
}

TEST(Daemon, KilledAndRestartedItCarriesOnFromItsLastSnapshot) {
    TempDir dir;
    const fs::path config = dir / "c.toml", state = dir / "state";
    write_text(config, daemon_test::sim_config(state, 0, 0.2));
    std::mt19937 random(20261213);  // fixed: the same kill moments every run
    std::uniform_int_distribution<int> delay_ms(200, 1200);
    Snapshot previous;
    for (int k = 0; k < 4; ++k) {
        const fs::path err = dir / ("stderr-" + std::to_string(k) + ".txt");
        NotifySocket socket(dir / ("notify-" + std::to_string(k)));
        DaemonProcess daemon(config, err, {{"NOTIFY_SOCKET", socket.path()}});
        std::vector<std::string> seen;
        ASSERT_TRUE(wait_for(socket, "READY=1", seen)) << read_text(err);
        // Restored from the snapshot the previous run left, whole.
        if (!previous.name.empty()) {
            EXPECT_NE(read_text(err).find(restored_line(previous)), std::string::npos) << read_text(err);
        }
        std::this_thread::sleep_for(std::chrono::milliseconds(delay_ms(random)));
        daemon.signal(SIGKILL);
        const int code = daemon.wait(kHang);
        // 0: the recording ended before the kill came.
        if (code != 0) {
            ASSERT_EQ(code, 128 + SIGKILL) << read_text(err);
        }
        const Snapshot s = newest_snapshot(config, state);
        if (s.name.empty()) continue;  // killed before its first snapshot
        EXPECT_GE(s.info.frames, previous.info.frames);
        EXPECT_GE(s.info.templates, previous.info.templates);
        EXPECT_GE(s.info.experiences, previous.info.experiences);
        previous = s;
        if (code == 0) break;
    }
    ASSERT_EQ(daemon_test::run_daemon(config, dir / "last.txt"), 0) << read_text(dir / "last.txt");
    if (!previous.name.empty()) {
        EXPECT_NE(read_text(dir / "last.txt").find(restored_line(previous)), std::string::npos);
    }
    const Snapshot final_map = newest_snapshot(config, state);
    EXPECT_EQ(final_map.info.frames, 1276u);
    // The map file holds all of the robot's state, so resuming from it is
    // exact: the interrupted runs end with the same bytes as an uninterrupted one.
    EXPECT_EQ(read_text(state / final_map.name), uninterrupted_final_map(dir));
}

TEST(Daemon, CorruptSnapshotIsSetAsideAndThePreviousOneUsed) {
    TempDir dir;
    const fs::path config = dir / "c.toml", state = dir / "state";
    write_text(config, daemon_test::sim_config(state, 0, 0.2));
    ASSERT_EQ(daemon_test::run_daemon(config, dir / "first.txt"), 0) << read_text(dir / "first.txt");
    const std::vector<std::string> names = list_snapshots(state.string());
    ASSERT_GE(names.size(), 2u) << read_text(dir / "first.txt");
    const std::string good_final = read_text(state / names[0]);
    std::string damaged = good_final;
    damaged[damaged.size() / 3] = static_cast<char>(damaged[damaged.size() / 3] ^ 1);
    write_text(state / names[0], damaged);
    const Snapshot previous = [&] {
        TempDir copy;
        fs::copy_file(state / names[1], copy / names[1]);
        return newest_snapshot(config, copy.path());
    }();

    ASSERT_EQ(daemon_test::run_daemon(config, dir / "second.txt"), 0) << read_text(dir / "second.txt");
    const std::string err = read_text(dir / "second.txt");
    EXPECT_NE(err.find("<4>ratslamd: corrupt snapshot set aside: " + names[0]), std::string::npos) << err;
    EXPECT_NE(err.find(restored_line(previous)), std::string::npos) << err;
    EXPECT_EQ(read_text(state / (names[0] + ".corrupt")), damaged);
    // It replayed the rest of the recording again and ended where the first run did.
    EXPECT_EQ(read_text(state / names[0]), good_final);
}

// The newest snapshot of `state` made again with `fleet` as its fleet state.
void give_fleet_state(const fs::path& config, const fs::path& state, const FleetState& fleet) {
    const std::string name = list_snapshots(state.string()).front();
    DaemonConfig c;
    std::string error;
    ASSERT_TRUE(load_daemon_config(config.string(), c, error)) << error;
    const std::string bytes = read_text(state / name);
    const auto* data = reinterpret_cast<const std::uint8_t*>(bytes.data());
    MapInfo info;
    ASSERT_TRUE(read_map_info(data, bytes.size(), info, error)) << error;
    Engine engine(c.engine.params, c.robot_id, info.image_width, info.image_height);
    ASSERT_TRUE(decode_map(data, bytes.size(), engine.robot(), info.image_width, info.image_height, error)) << error;
    const std::vector<std::uint8_t> with = encode_map(engine.robot(), info.image_width, info.image_height, &fleet);
    write_text(state / name, std::string(with.begin(), with.end()));
}

// A fleet robot's snapshot says which peers it merged: restarted, the daemon
// keeps them merged and saves them again; a state that does not fit the robot
// stops the start, naming the snapshot.
TEST(Daemon, ARestartKeepsTheFleetStateOfItsSnapshot) {
    TempDir dir;
    const fs::path config = dir / "c.toml", state = dir / "state";
    write_text(config, daemon_test::sim_config(state, 0, 0.2));
    ASSERT_EQ(daemon_test::run_daemon(config, dir / "first.txt"), 0) << read_text(dir / "first.txt");
    DaemonConfig c;
    std::string error;
    ASSERT_TRUE(load_daemon_config(config.string(), c, error)) << error;
    FleetState fleet;
    fleet.merged.push_back({5, identity_transform(c.engine.params.pc.pc_dim_xy, c.engine.params.pc.pc_dim_th)});
    fleet.merged[0].to_own.tx = 1.5;
    give_fleet_state(config, state, fleet);
    const std::string name = list_snapshots(state.string()).front();

    ASSERT_EQ(daemon_test::run_daemon(config, dir / "second.txt"), 0) << read_text(dir / "second.txt");
    const std::string err = read_text(dir / "second.txt");
    EXPECT_NE(err.find("<6>ratslamd: restored " + name + ": "), std::string::npos) << err;
    EXPECT_NE(err.find("experiences, 1 peer(s) merged"), std::string::npos) << err;
    // Its last snapshot carries the state on.
    const std::string bytes = read_text(state / list_snapshots(state.string()).front());
    const auto* data = reinterpret_cast<const std::uint8_t*>(bytes.data());
    MapInfo info;
    ASSERT_TRUE(read_map_info(data, bytes.size(), info, error)) << error;
    Engine engine(c.engine.params, c.robot_id, info.image_width, info.image_height);
    FleetState back;
    ASSERT_TRUE(decode_map(data, bytes.size(), engine.robot(), info.image_width, info.image_height, error, &back))
        << error;
    ASSERT_EQ(back.merged.size(), 1u);
    EXPECT_EQ(back.merged[0].robot, 5u);
    EXPECT_EQ(back.merged[0].to_own.tx, 1.5);

    fleet.merged[0].robot = static_cast<std::uint16_t>(c.robot_id);
    give_fleet_state(config, state, fleet);
    const std::string misfit = list_snapshots(state.string()).front();
    EXPECT_NE(daemon_test::run_daemon(config, dir / "third.txt"), 0);
    const std::string third = read_text(dir / "third.txt");
    EXPECT_NE(third.find(misfit), std::string::npos) << third;
    EXPECT_NE(third.find("is this robot"), std::string::npos) << third;
}

// Arenas far too small for the recording: the daemon maps on to the end
// (docs/configuration.md, "When an arena is full"), warns once per arena,
// counts the refusals in its status and the map, and exits 0.
TEST(Daemon, FullArenasAreReportedOnceAndTheRunGoesOn) {
    TempDir dir;
    write_text(dir / "c.toml", daemon_test::sim_config(dir / "state", 0, 60) +
                                   "vt_max_templates = 25\nexp_max_experiences = 40\nexp_max_links = 45\n");
    NotifySocket socket(dir / "notify");
    DaemonProcess daemon(dir / "c.toml", dir / "stderr.txt", {{"NOTIFY_SOCKET", socket.path()}});
    std::vector<std::string> seen;
    drain(socket, daemon, seen);
    const std::string err = read_text(dir / "stderr.txt");
    ASSERT_EQ(daemon.wait(kHang), 0) << err;
    ASSERT_GE(seen.size(), 2u);
    const std::string last_status = seen[seen.size() - 2];
    EXPECT_TRUE(starts_with(last_status, "STATUS=frames 1276, templates 25, experiences 40, dropped 0, refused "))
        << last_status;
    for (const char* warning : {"<4>ratslamd: template arena full (vt_max_templates = 25)",
                                "<4>ratslamd: experience arena full (exp_max_experiences = 40)"}) {
        const std::size_t at = err.find(warning);
        EXPECT_NE(at, std::string::npos) << warning << "\n" << err;
        EXPECT_EQ(err.find(warning, at + 1), std::string::npos) << "more than once: " << warning;
    }
    // The final snapshot holds the full arenas and the refusals.
    const Snapshot snap = newest_snapshot(dir / "c.toml", dir / "state");
    ASSERT_FALSE(snap.name.empty());
    EXPECT_EQ(snap.info.frames, 1276u);
    EXPECT_EQ(snap.info.templates, 25u);
    EXPECT_EQ(snap.info.experiences, 40u);
    const RobotCounters& n = snap.engine->robot().counters();
    EXPECT_GT(n.templates_refused, 0u);
    EXPECT_GT(n.experiences_refused, 0u);
    EXPECT_EQ(n.templates_created, 25u);
    EXPECT_EQ(last_status, "STATUS=frames 1276, templates 25, experiences 40, dropped 0, refused " +
                               std::to_string(n.templates_refused) + "/" + std::to_string(n.experiences_refused) +
                               "/" + std::to_string(n.links_refused));
}

}  // namespace
}  // namespace ratslam::daemon
