// Three ratslamd processes, each replaying its part of the roads scenario,
// sharing over UDP with one fleet key: they find each other by multicast (on
// a virtual LAN of network namespaces when the test may make one, as root;
// otherwise on loopback from static peer lists), merge on the fly, end
// holding the same shared structure, and that map is the one the offline run
// of the same recordings (`ratslam fleet`) makes. And a peer with the wrong
// key is never heard.
#include <gtest/gtest.h>
#include <unistd.h>

#include <array>
#include <cmath>
#include <csignal>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <map>
#include <memory>
#include <sstream>
#include <string>
#include <vector>

#include "daemon_config.hpp"
#include "daemon_harness.hpp"
#include "fleet_link.hpp"
#include "ratslam/engine.hpp"
#include "ratslam/map_file.hpp"
#include "snapshots.hpp"

namespace ratslam::daemon {
namespace {

using daemon_test::DaemonProcess;
using daemon_test::NotifySocket;
using daemon_test::read_text;
using daemon_test::TempDir;
using daemon_test::VirtualLan;
using daemon_test::write_text;
namespace fs = std::filesystem;

constexpr int kRobots = 3;
constexpr int kTimeoutMs = 240000;

// Ports unlikely to clash with another run on the same machine.
int base_port() { return 20000 + static_cast<int>(getpid() % 20000) * 2; }

// port0 0: on a VirtualLan, every daemon on the default port, finding the
// others by multicast on eth0; else on loopback, robot r on port0 + r with the
// others as static peers.
std::string fleet_config(const TempDir& dir, int robot, int port0, const std::string& key_file) {
    std::ostringstream s;
    s << "[daemon]\n"
      << "state_directory = \"" << (dir / ("state" + std::to_string(robot))).string() << "\"\n"
      << "snapshot_interval_s = 5\n"
      << "robot_id = " << robot << "\n"
      << "source = \"sim\"\nscenario = \"roads\"\nrun = \"" << static_cast<char>('A' + robot) << "\"\n"
      << "rate = 2\n"
      << "\n[fleet]\nenabled = true\n"
      << "key_file = \"" << key_file << "\"\n"
      << "confirm_m = 2\n";
    if (port0 == 0) {
        s << "multicast = true\nmulticast_interface = \"eth0\"\npeers = [";
    } else {
        s << "multicast = false\nport = " << port0 + robot << "\npeers = [";
        for (int other = 0, n = 0; other < kRobots; ++other)
            if (other != robot) s << (n++ ? ", " : "") << "\"127.0.0.1:" << port0 + other << "\"";
    }
    // The roads scenario's engine keys (ratslam sim roads writes them as config.ini).
    s << "]\n\n[ratslam]\n"
      << "template_x_size = 32\ntemplate_y_size = 12\nvt_shift_match = 4\nvt_step_match = 1\n"
      << "vt_match_threshold = 0.03\nvt_peer_match_threshold = 0.05\nvt_normalisation = 0.4\npc_dim_xy = 30\n"
      << "pc_cell_x_size = 0.6\n"
      << "exp_delta_pc_threshold = 2\npc_vt_inject_energy = 0.15\nexp_loops = 20\nexp_initial_em_deg = 0\n";
    return s.str();
}

// "key V," or "key V" at the end, from a status line.
std::string field(const std::string& status, const std::string& key) {
    const std::size_t at = status.find(", " + key + " ");
    if (at == std::string::npos) return "";
    const std::size_t from = at + key.size() + 3;
    return status.substr(from, status.find(',', from) - from);
}

// A map file's experiences by (robot, seq), and its link count.
struct MapContents {
    std::map<std::pair<std::uint16_t, std::uint32_t>, std::pair<double, double>> places;
    std::uint32_t templates = 0, links = 0;
};

MapContents load_map(const fs::path& file, const Params& params, std::uint16_t robot) {
    MapContents m;
    const std::string bytes = read_text(file);
    const auto* data = reinterpret_cast<const std::uint8_t*>(bytes.data());
    MapInfo info;
    std::string error;
    EXPECT_TRUE(read_map_info(data, bytes.size(), info, error)) << file << ": " << error;
    Engine engine(params, robot, info.image_width, info.image_height);
    EXPECT_TRUE(decode_map(data, bytes.size(), engine.robot(), info.image_width, info.image_height, error))
        << file << ": " << error;
    const ExperienceMap& em = engine.map().experiences();
    for (std::uint32_t i = 0; i < em.size(); ++i)
        m.places[{em.experience(i).id.robot, em.experience(i).id.seq}] = {em.experience(i).x, em.experience(i).y};
    m.templates = engine.map().templates().size();
    m.links = em.link_count();
    return m;
}

// How far apart two maps of one robot are: the share of `a`'s experiences
// that `b` also holds, and the RMS and largest distance between the places
// the two maps give those, after the rigid motion that fits them best
// (relaxation keeps a map's shape, not where it sits in its frame).
struct MapDifference {
    double common_share = 0.0, rms_m = 0.0, max_m = 0.0;
};

MapDifference compare(const MapContents& a, const MapContents& b) {
    std::vector<std::pair<std::pair<double, double>, std::pair<double, double>>> pairs;
    for (const auto& [id, p] : a.places)
        if (const auto it = b.places.find(id); it != b.places.end()) pairs.emplace_back(p, it->second);
    MapDifference d;
    if (pairs.empty()) return d;
    const double n = static_cast<double>(pairs.size());
    d.common_share = n / static_cast<double>(a.places.size());
    // The least-squares SE(2) from a's places to b's (centroids, then the angle).
    double ax = 0, ay = 0, bx = 0, by = 0;
    for (const auto& [p, q] : pairs) ax += p.first / n, ay += p.second / n, bx += q.first / n, by += q.second / n;
    double dot = 0, cross = 0;
    for (const auto& [p, q] : pairs) {
        const double px = p.first - ax, py = p.second - ay, qx = q.first - bx, qy = q.second - by;
        dot += px * qx + py * qy;
        cross += px * qy - py * qx;
    }
    const double th = std::atan2(cross, dot), c = std::cos(th), s = std::sin(th);
    double sum = 0.0;
    for (const auto& [p, q] : pairs) {
        const double px = p.first - ax, py = p.second - ay;
        const double e = std::hypot(bx + c * px - s * py - q.first, by + s * px + c * py - q.second);
        sum += e * e;
        d.max_m = std::max(d.max_m, e);
    }
    d.rms_m = std::sqrt(sum / n);
    return d;
}

int run_ratslam(const std::string& args, const fs::path& log) {
    const std::string command = std::string(RATSLAM_EXE) + " " + args + " > " + log.string() + " 2>&1";
    return std::system(command.c_str());
}

// A map file of robot `robot` against the ground truth of dir/sim (robots A,
// B, C): `ratslam eval`'s experience-map RMSE after one SE(2) alignment.
bool map_error(const TempDir& dir, const fs::path& map_file, int robot, double& rmse) {
    const std::string name(1, static_cast<char>('A' + robot));
    std::string args = "eval " + map_file.string() + " --truth " + (dir / ("sim/" + name)).string();
    // --truth-of names every robot but the map's own.
    for (int other = 0; other < kRobots; ++other)
        if (other != robot)
            args += " --truth-of " + std::to_string(other) + "=" +
                    (dir / ("sim/" + std::string(1, static_cast<char>('A' + other)))).string();
    const fs::path json = dir / "eval.json";
    if (run_ratslam(args + " --json " + json.string(), dir / "eval.log") != 0) {
        ADD_FAILURE() << read_text(dir / "eval.log");
        return false;
    }
    const std::string text = read_text(json);
    const std::size_t at = text.find("\"ate_se2\"");
    if (at == std::string::npos) {
        ADD_FAILURE() << text;
        return false;
    }
    rmse = std::stod(text.substr(text.find("\"rmse\":", at) + 7));
    return true;
}

TEST(FleetDaemons, EachLoopClosedBetweenTheMapsIsLoggedOnceWithItsJoins) {
    char line[256] = "untouched";
    // Since the merges: 6 joins where the map agreed, no closure. Routine:
    // counted in the status line, not logged.
    const MeetingCounters routine{6, 0, 0, 0};
    EXPECT_EQ(meeting_closure_line(line, sizeof line, 80, routine, MeetingCounters{}), 0);
    EXPECT_STREQ(line, "untouched");
    // A closure of 4 joins at frame 120 (one join refused for a full arena).
    const MeetingCounters first{10, 4, 1, 1};
    ASSERT_GT(meeting_closure_line(line, sizeof line, 120, first, routine), 0);
    EXPECT_STREQ(line,
                 "met peers' places again off the map at frame 120: a loop closed between the maps, 4 joins "
                 "(since the merges 10 joins, 4 of them in 1 closures; 1 refused for a full link arena)");
    // Logged once: more routine joins after it say nothing.
    std::snprintf(line, sizeof line, "untouched");
    EXPECT_EQ(meeting_closure_line(line, sizeof line, 130, MeetingCounters{12, 4, 1, 1}, first), 0);
    EXPECT_STREQ(line, "untouched");
    // The next closure counts only its own joins.
    ASSERT_GT(meeting_closure_line(line, sizeof line, 200, MeetingCounters{15, 7, 2, 1}, first), 0);
    EXPECT_NE(std::string(line).find("at frame 200: a loop closed between the maps, 3 joins (since the merges "
                                     "15 joins, 7 of them in 2 closures;"),
              std::string::npos)
        << line;
}

TEST(FleetDaemons, ThreeDaemonsDiscoverEachOtherMergeOnTheFlyAndEndWithTheOfflineMap) {
#if defined(__SANITIZE_ADDRESS__)
    GTEST_SKIP() << "three real-time daemons: run in the optimised build";
#endif
    TempDir dir;
    const std::string key_file = (dir / "fleet.key").string();
    write_text(key_file, "00112233445566778899aabbccddeeff00112233445566778899aabbccddeeff\n");
    std::unique_ptr<VirtualLan> lan;
    if (::geteuid() == 0) {
        lan = std::make_unique<VirtualLan>(kRobots);
        if (!lan->ok()) {
            std::printf("no virtual LAN (failed: %s): static peers on loopback\n", lan->error().c_str());
            lan.reset();
        }
    }
    const int port0 = lan ? 0 : base_port();
    RecordProperty("discovery", lan ? "multicast on a virtual LAN" : "static peers on loopback");
    std::printf("discovery: %s\n", lan ? "multicast on a virtual LAN (10.77.0.1-3, eth0)" : "static peers on loopback");
    std::vector<std::unique_ptr<NotifySocket>> sockets;
    std::vector<std::unique_ptr<DaemonProcess>> daemons;
    for (int r = 0; r < kRobots; ++r) {
        const auto config = dir / ("robot" + std::to_string(r) + ".toml");
        write_text(config, fleet_config(dir, r, port0, key_file));
        sockets.push_back(std::make_unique<NotifySocket>(dir / ("notify" + std::to_string(r))));
        daemons.push_back(std::make_unique<DaemonProcess>(config, dir / ("stderr" + std::to_string(r) + ".txt"),
                                                          std::map<std::string, std::string>{
                                                              {"NOTIFY_SOCKET", sockets.back()->path()}},
                                                          lan ? lan->host_namespace(r) : ""));
    }
    // Until every daemon has replayed its part, merged both peers, says the
    // same structure digest as the others and has relaxed its map to rest.
    std::vector<std::string> last(kRobots);
    bool converged = false;
    for (int waited = 0; waited < kTimeoutMs && !converged; waited += 30) {
        for (int r = 0; r < kRobots; ++r)
            for (std::string m = sockets[r]->receive(10); !m.empty(); m = sockets[r]->receive(0))
                if (m.rfind("STATUS=", 0) == 0) last[r] = m;
        converged = true;
        for (int r = 0; r < kRobots; ++r)
            converged = converged && field(last[r], "merged") == "2" &&
                        field(last[r], "structure") == field(last[0], "structure") &&
                        !field(last[r], "structure").empty() && field(last[r], "map") == "settled";
        for (int r = 0; r < kRobots; ++r)
            ASSERT_TRUE(daemons[r]->running()) << "robot " << r << " stopped:\n"
                                              << read_text(dir / ("stderr" + std::to_string(r) + ".txt"));
    }
    for (int r = 0; r < kRobots; ++r) {
        RecordProperty("status_" + std::to_string(r), last[r]);
        daemons[r]->signal(SIGTERM);
    }
    for (int r = 0; r < kRobots; ++r) {
        const std::string log = read_text(dir / ("stderr" + std::to_string(r) + ".txt"));
        EXPECT_EQ(daemons[r]->wait(60000), 0) << log;
        EXPECT_NE(log.find("merged robot"), std::string::npos) << log;
    }
    ASSERT_TRUE(converged) << "last statuses:\n" << last[0] << "\n" << last[1] << "\n" << last[2];
    for (int r = 0; r < kRobots; ++r) EXPECT_EQ(field(last[r], "packets dropped"), "0") << last[r];
    // After its merges robot A meets its peers' places again where its map
    // agrees (6 joins offline at either latency below, no closure): counted.
    const std::string met_again = field(last[0], "met again");
    EXPECT_GE(std::atoi(met_again.c_str()), 1) << last[0];
    EXPECT_NE(met_again.find(" joins / "), std::string::npos) << last[0];

    // The same recordings offline: `ratslam fleet` plays them interleaved in
    // one process, sharing the same deltas without a network, with the
    // deltas delivered at once and 0.3 s late. Over a network the timing
    // decides which frames the merges fall on (A merges B at its frame 277
    // offline with the deltas at once, 278 to 281 at 0.1 to 0.4 s; C at 51,
    // or 53 to 84): 0.244 m against the ground truth, or 0.29 to 0.30 m. Each
    // daemon map is held to the nearer of the two.
    ASSERT_EQ(run_ratslam("sim roads --seed 1 --out " + (dir / "sim").string(), dir / "sim.log"), 0)
        << read_text(dir / "sim.log");
    const std::array<std::string, 2> latencies = {"0", "0.3"};  // the two maps a network run can end with
    for (const std::string& latency : latencies)
        ASSERT_EQ(run_ratslam("fleet " + (dir / "sim/A").string() + " " + (dir / "sim/B").string() + " " +
                                  (dir / "sim/C").string() + " --confirm-m 2 --latency " + latency + " --out " +
                                  (dir / ("offline-" + latency)).string(),
                              dir / "offline.log"),
                  0)
            << read_text(dir / "offline.log");
    for (int r = 0; r < kRobots; ++r) {
        const std::string name(1, static_cast<char>('A' + r)), state = "state" + std::to_string(r);
        DaemonConfig c;
        std::string error;
        ASSERT_TRUE(load_daemon_config((dir / ("robot" + std::to_string(r) + ".toml")).string(), c, error)) << error;
        const std::vector<std::string> snapshots = list_snapshots((dir / state).string());
        ASSERT_FALSE(snapshots.empty());
        const fs::path online_file = dir / state / snapshots.front();
        const MapContents online = load_map(online_file, c.engine.params, c.robot_id);
        std::size_t nearer = 0;
        std::vector<MapContents> offline;
        std::vector<MapDifference> apart;
        for (const std::string& latency : latencies) {
            offline.push_back(load_map(dir / ("offline-" + latency) / name / "map.rsm", c.engine.params, c.robot_id));
            apart.push_back(compare(online, offline.back()));
            if (apart.back().rms_m < apart[nearer].rms_m) nearer = apart.size() - 1;
        }
        const MapContents& twin = offline[nearer];
        const MapDifference& d = apart[nearer];
        const MapDifference back = compare(twin, online);
        double online_error = 0.0, offline_error = 0.0;
        ASSERT_TRUE(map_error(dir, online_file, r, online_error));
        ASSERT_TRUE(map_error(dir, dir / ("offline-" + latencies[nearer]) / name / "map.rsm", r, offline_error));
        std::printf("robot %d: daemon %zu experiences, %u links, %u templates; nearer offline run (latency %s s) "
                    "%zu, %u, %u; %.1f%% / %.1f%% held by both, %.3f m RMS apart (%.3f m from the other), %.3f m "
                    "at most; error %.3f m / %.3f m\n",
                    r, online.places.size(), online.links, online.templates, latencies[nearer].c_str(),
                    twin.places.size(), twin.links, twin.templates, 100.0 * d.common_share, 100.0 * back.common_share,
                    d.rms_m, apart[1 - nearer].rms_m, d.max_m, online_error, offline_error);
        // Which views a robot learns itself and which it has from a peer
        // depends on when the peer's arrive, so a few items differ; the rest
        // is one structure: the same experiences.
        const double n = static_cast<double>(twin.places.size());
        EXPECT_LE(std::abs(static_cast<double>(online.places.size()) - n), 0.02 * n);
        EXPECT_GE(d.common_share, 0.97);
        EXPECT_GE(back.common_share, 0.97);
        // Where they sit: in four runs 0.016 to 0.19 m RMS from the nearer
        // offline map (0.11 to 0.25 m from the other). Against the ground
        // truth a map that far from its twin can be that much worse (the
        // twin's alignment would do), and no more.
        RecordProperty("rms_apart_m_" + std::to_string(r), std::to_string(d.rms_m));
        RecordProperty("error_m_" + std::to_string(r), std::to_string(online_error));
        EXPECT_LE(d.rms_m, 0.6) << "metres apart after one rigid alignment";
        EXPECT_LE(online_error, offline_error + d.rms_m) << "the daemons' map against the ground truth";
    }
}

// Two daemons on loopback, robot r with config_text[r] (fleet_config's, its
// peer list naming the other one), for 6 s, then on (up to 20 s in all) until
// each one's status counts a dropped packet: each one's last STATUS line. (On
// a loaded machine a daemon may start late and its last status of the 6 s
// come before the peer's first announcement reached it.)
std::vector<std::string> run_two(const TempDir& dir, int port0, std::vector<std::string> config_text) {
    std::vector<std::unique_ptr<NotifySocket>> sockets;
    std::vector<std::unique_ptr<DaemonProcess>> daemons;
    for (int r = 0; r < 2; ++r) {
        const auto config = dir / ("robot" + std::to_string(r) + ".toml");
        std::string& text = config_text[static_cast<std::size_t>(r)];
        const std::string other = "\"127.0.0.1:" + std::to_string(port0 + 1 - r) + "\"";
        const std::size_t p = text.find("peers = [");
        text.replace(p, text.find(']', p) - p + 1, "peers = [" + other + "]");
        write_text(config, text);
        sockets.push_back(std::make_unique<NotifySocket>(dir / ("notify" + std::to_string(r))));
        daemons.push_back(std::make_unique<DaemonProcess>(config, dir / ("stderr" + std::to_string(r) + ".txt"),
                                                          std::map<std::string, std::string>{
                                                              {"NOTIFY_SOCKET", sockets.back()->path()}}));
    }
    // Long enough for many announcements (every 0.5 s) each way.
    std::vector<std::string> last(2);
    const auto dropped_some = [&last] {
        for (const std::string& s : last)
            if (field(s, "packets dropped").empty() || field(s, "packets dropped") == "0") return false;
        return true;
    };
    for (int waited = 0; waited < 6000 || (waited < 20000 && !dropped_some()); waited += 20)
        for (int r = 0; r < 2; ++r)
            for (std::string m = sockets[r]->receive(10); !m.empty(); m = sockets[r]->receive(0))
                if (m.rfind("STATUS=", 0) == 0) last[r] = m;
    for (int r = 0; r < 2; ++r) daemons[r]->signal(SIGTERM);
    for (int r = 0; r < 2; ++r)
        EXPECT_EQ(daemons[r]->wait(60000), 0) << read_text(dir / ("stderr" + std::to_string(r) + ".txt"));
    return last;
}

TEST(FleetDaemons, APeerWithAnotherKeyIsNeverHeard) {
#if defined(__SANITIZE_ADDRESS__)
    GTEST_SKIP() << "real-time daemons: run in the optimised build";
#endif
    TempDir dir;
    const int port0 = base_port() + 10;
    const std::string key_a = (dir / "a.key").string(), key_b = (dir / "b.key").string();
    write_text(key_a, "00112233445566778899aabbccddeeff00112233445566778899aabbccddeeff\n");
    write_text(key_b, "ff112233445566778899aabbccddeeff00112233445566778899aabbccddeeff\n");
    const std::vector<std::string> last =
        run_two(dir, port0, {fleet_config(dir, 0, port0, key_a), fleet_config(dir, 1, port0, key_b)});
    for (int r = 0; r < 2; ++r) {
        EXPECT_EQ(field(last[r], "peers"), "0") << last[r];
        EXPECT_EQ(field(last[r], "merged"), "0") << last[r];
        EXPECT_NE(field(last[r], "packets dropped"), "0") << "the other key's packets are dropped and counted";
    }
}

// The same key, but robot 1 configured with another pose-cell network: its
// places mean nothing to robot 0 and the other way round. Each says so, once,
// naming the other robot, and never takes it as a peer.
TEST(FleetDaemons, APeerOfAnotherGeometryIsNamedAndNeverHeard) {
#if defined(__SANITIZE_ADDRESS__)
    GTEST_SKIP() << "real-time daemons: run in the optimised build";
#endif
    TempDir dir;
    const int port0 = base_port() + 12;
    const std::string key = (dir / "fleet.key").string();
    write_text(key, "00112233445566778899aabbccddeeff00112233445566778899aabbccddeeff\n");
    std::string other = fleet_config(dir, 1, port0, key);
    const std::string dim = "pc_dim_xy = 30\n";
    ASSERT_NE(other.find(dim), std::string::npos);
    other.replace(other.find(dim), dim.size(), "pc_dim_xy = 40\n");
    const std::vector<std::string> last = run_two(dir, port0, {fleet_config(dir, 0, port0, key), other});
    for (int r = 0; r < 2; ++r) {
        EXPECT_EQ(field(last[r], "peers"), "0") << last[r];
        EXPECT_EQ(field(last[r], "merged"), "0") << last[r];
        EXPECT_NE(field(last[r], "packets dropped"), "0") << last[r];
        const std::string log = read_text(dir / ("stderr" + std::to_string(r) + ".txt"));
        const std::string named = "fleet: robot " + std::to_string(1 - r) + " has another template or pose-cell geometry";
        const std::size_t at = log.find(named);
        EXPECT_NE(at, std::string::npos) << log;
        if (at != std::string::npos) {
            EXPECT_EQ(log.find(named, at + 1), std::string::npos) << "said once: " << log;
        }
    }
}

}  // namespace
}  // namespace ratslam::daemon
