// Three ratslamd processes on loopback, each replaying its part of the roads
// scenario, sharing over UDP (static peers, one fleet key): they merge on the
// fly and end holding the same shared structure. And a peer with the wrong
// key is never heard.
#include <gtest/gtest.h>
#include <unistd.h>

#include <csignal>
#include <cstdint>
#include <sstream>
#include <string>
#include <vector>

#include "daemon_harness.hpp"

namespace ratslam::daemon {
namespace {

using daemon_test::DaemonProcess;
using daemon_test::NotifySocket;
using daemon_test::read_text;
using daemon_test::TempDir;
using daemon_test::write_text;

constexpr int kRobots = 3;
constexpr int kTimeoutMs = 240000;

// Ports unlikely to clash with another run on the same machine.
int base_port() { return 20000 + static_cast<int>(getpid() % 20000) * 2; }

std::string fleet_config(const TempDir& dir, int robot, int port0, const std::string& key_file) {
    std::ostringstream s;
    s << "[daemon]\n"
      << "state_directory = \"" << (dir / ("state" + std::to_string(robot))).string() << "\"\n"
      << "snapshot_interval_s = 5\n"
      << "robot_id = " << robot << "\n"
      << "source = \"sim\"\nscenario = \"roads\"\nrun = \"" << static_cast<char>('A' + robot) << "\"\n"
      << "rate = 2\n"
      << "\n[fleet]\nenabled = true\nmulticast = false\n"
      << "port = " << port0 + robot << "\n"
      << "key_file = \"" << key_file << "\"\n"
      << "confirm_m = 2\n"
      << "peers = [";
    for (int other = 0, n = 0; other < kRobots; ++other)
        if (other != robot) s << (n++ ? ", " : "") << "\"127.0.0.1:" << port0 + other << "\"";
    // The roads scenario's engine keys (ratslam sim roads writes them as config.ini).
    s << "]\n\n[ratslam]\n"
      << "template_x_size = 32\ntemplate_y_size = 12\nvt_shift_match = 4\nvt_step_match = 1\n"
      << "vt_match_threshold = 0.03\nvt_normalisation = 0.4\npc_dim_xy = 30\npc_cell_x_size = 0.6\n"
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

TEST(FleetDaemons, ThreeDaemonsOnLoopbackMergeOnTheFlyAndEndWithOneStructure) {
#if defined(__SANITIZE_ADDRESS__)
    GTEST_SKIP() << "three real-time daemons: run in the optimised build";
#endif
    TempDir dir;
    const std::string key_file = (dir / "fleet.key").string();
    write_text(key_file, "00112233445566778899aabbccddeeff00112233445566778899aabbccddeeff\n");
    const int port0 = base_port();
    std::vector<std::unique_ptr<NotifySocket>> sockets;
    std::vector<std::unique_ptr<DaemonProcess>> daemons;
    for (int r = 0; r < kRobots; ++r) {
        const auto config = dir / ("robot" + std::to_string(r) + ".toml");
        write_text(config, fleet_config(dir, r, port0, key_file));
        sockets.push_back(std::make_unique<NotifySocket>(dir / ("notify" + std::to_string(r))));
        daemons.push_back(std::make_unique<DaemonProcess>(config, dir / ("stderr" + std::to_string(r) + ".txt"),
                                                          std::map<std::string, std::string>{
                                                              {"NOTIFY_SOCKET", sockets.back()->path()}}));
    }
    // Until every daemon has replayed its part, merged both peers and says
    // the same structure digest as the others.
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
                        !field(last[r], "structure").empty();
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
    std::vector<std::unique_ptr<NotifySocket>> sockets;
    std::vector<std::unique_ptr<DaemonProcess>> daemons;
    for (int r = 0; r < 2; ++r) {
        const auto config = dir / ("robot" + std::to_string(r) + ".toml");
        std::string text = fleet_config(dir, r, port0, r == 0 ? key_a : key_b);
        // Two robots only: robot r's peer list names the other one.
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
    for (int waited = 0; waited < 6000; waited += 20)
        for (int r = 0; r < 2; ++r)
            for (std::string m = sockets[r]->receive(10); !m.empty(); m = sockets[r]->receive(0))
                if (m.rfind("STATUS=", 0) == 0) last[r] = m;
    for (int r = 0; r < 2; ++r) daemons[r]->signal(SIGTERM);
    for (int r = 0; r < 2; ++r) {
        EXPECT_EQ(daemons[r]->wait(60000), 0) << read_text(dir / ("stderr" + std::to_string(r) + ".txt"));
        EXPECT_EQ(field(last[r], "peers"), "0") << last[r];
        EXPECT_EQ(field(last[r], "merged"), "0") << last[r];
        EXPECT_NE(field(last[r], "packets dropped"), "0") << "the other key's packets are dropped and counted";
    }
}

}  // namespace
}  // namespace ratslam::daemon
