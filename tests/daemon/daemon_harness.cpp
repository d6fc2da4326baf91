#include "daemon_harness.hpp"

#include <fcntl.h>
#include <sched.h>
#include <poll.h>
#include <signal.h>
#include <sys/socket.h>
#include <sys/un.h>
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <cstdlib>
#include <cstring>
#include <fstream>
#include <random>
#include <sstream>
#include <stdexcept>
#include <thread>

namespace ratslam::daemon_test {

TempDir::TempDir() {
    std::random_device rd;
    path_ = fs::temp_directory_path() / ("ratslamd-test-" + std::to_string(getpid()) + "-" + std::to_string(rd()));
    fs::create_directories(path_);
}

TempDir::~TempDir() {
    std::error_code ec;
    if (std::getenv("RATSLAM_KEEP_TEST_DIRS") == nullptr) fs::remove_all(path_, ec);
}

NotifySocket::NotifySocket(const fs::path& path) : path_(path.string()) {
    fd_ = ::socket(AF_UNIX, SOCK_DGRAM | SOCK_CLOEXEC, 0);
    sockaddr_un a{};
    a.sun_family = AF_UNIX;
    if (fd_ < 0 || path_.size() >= sizeof a.sun_path) throw std::runtime_error("notify socket: " + path_);
    std::memcpy(a.sun_path, path_.c_str(), path_.size());
    if (::bind(fd_, reinterpret_cast<const sockaddr*>(&a), sizeof a) != 0)
        throw std::runtime_error("bind " + path_ + ": " + std::strerror(errno));
}

NotifySocket::~NotifySocket() {
    if (fd_ >= 0) ::close(fd_);
    ::unlink(path_.c_str());
}

std::string NotifySocket::receive(int timeout_ms) {
    pollfd p{fd_, POLLIN, 0};
    if (::poll(&p, 1, timeout_ms) <= 0) return "";
    char buf[4096];
    const ssize_t n = ::recv(fd_, buf, sizeof buf, 0);
    return n > 0 ? std::string(buf, static_cast<std::size_t>(n)) : "";
}

DaemonProcess::DaemonProcess(const fs::path& config, const fs::path& stderr_file,
                             const std::map<std::string, std::string>& env, const std::string& network_namespace) {
    pid_ = ::fork();
    if (pid_ < 0) throw std::runtime_error("fork failed");
    if (pid_ > 0) return;
    // The child: only async-signal-safe calls would be strictly correct after
    // fork in a threaded program; the test runner is single-threaded.
    const int err = ::open(stderr_file.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0644);
    if (err >= 0) ::dup2(err, 2);
    for (const auto& [k, v] : env) ::setenv(k.c_str(), v.c_str(), 1);
    if (!network_namespace.empty()) {
        const int ns = ::open(network_namespace.c_str(), O_RDONLY | O_CLOEXEC);
        if (ns < 0 || ::setns(ns, CLONE_NEWNET) != 0) ::_exit(126);
    }
    const std::string c = config.string();
    ::execl(RATSLAMD_EXE, RATSLAMD_EXE, "--config", c.c_str(), static_cast<char*>(nullptr));
    ::_exit(127);
}

DaemonProcess::~DaemonProcess() {
    if (running()) {
        ::kill(pid_, SIGKILL);
        wait(60000);
    }
}

void DaemonProcess::signal(int sig) const { ::kill(pid_, sig); }

bool DaemonProcess::running() {
    if (status_ >= 0) return false;
    int s = 0;
    if (::waitpid(pid_, &s, WNOHANG) != pid_) return true;
    status_ = WIFEXITED(s) ? WEXITSTATUS(s) : 128 + WTERMSIG(s);
    return false;
}

int DaemonProcess::wait(int timeout_ms) {
    for (int waited = 0; running(); waited += 10) {
        if (waited >= timeout_ms) return -1;
        std::this_thread::sleep_for(std::chrono::milliseconds(10));
    }
    return status_;
}

VirtualLan::VirtualLan(int hosts) : prefix_("ratslam-" + std::to_string(getpid()) + "-") {
    const std::string lan = prefix_ + "lan";
    ok_ = run("ip netns add " + lan);
    if (ok_) namespaces_.push_back(lan);
    // No multicast snooping: with no IGMP querier on the bridge, it floods the group to every port.
    ok_ = ok_ && run("ip -n " + lan + " link add br0 type bridge mcast_snooping 0") &&
          run("ip -n " + lan + " link set br0 up");
    for (int h = 0; ok_ && h < hosts; ++h) {
        const std::string ns = prefix_ + std::to_string(h), port = "port" + std::to_string(h);
        ok_ = run("ip netns add " + ns);
        if (ok_) namespaces_.push_back(ns);
        ok_ = ok_ && run("ip link add eth0 netns " + ns + " type veth peer name " + port + " netns " + lan) &&
              run("ip -n " + lan + " link set " + port + " master br0 up") &&
              run("ip -n " + ns + " addr add " + address(h) + "/24 dev eth0") &&
              run("ip -n " + ns + " link set eth0 up") && run("ip -n " + ns + " link set lo up");
    }
}

VirtualLan::~VirtualLan() {
    for (const std::string& ns : namespaces_) run("ip netns delete " + ns);
}

std::string VirtualLan::host_namespace(int host) const { return "/run/netns/" + prefix_ + std::to_string(host); }

bool VirtualLan::run(const std::string& command) {
    if (std::system((command + " > /dev/null 2>&1").c_str()) == 0) return true;
    if (error_.empty()) error_ = command;
    return false;
}

int run_daemon(const fs::path& config, const fs::path& stderr_file, const std::map<std::string, std::string>& env,
               int timeout_ms) {
    DaemonProcess d(config, stderr_file, env);
    return d.wait(timeout_ms);
}

std::string read_text(const fs::path& file) {
    std::ifstream in(file, std::ios::binary);
    std::ostringstream s;
    s << in.rdbuf();
    return s.str();
}

void write_text(const fs::path& file, const std::string& text) {
    std::ofstream(file, std::ios::binary) << text;
}

std::string sim_config(const fs::path& state, double rate, double snapshot_interval_s) {
    std::ostringstream s;
    s << "[daemon]\n"
      << "state_directory = \"" << state.string() << "\"\n"
      << "snapshot_interval_s = " << snapshot_interval_s << "\n"
      << "source = \"sim\"\n"
      << "scenario = \"loop\"\n"
      << "rate = " << rate << "\n"
      << "\n[ratslam]\n"
      << "template_x_size = 32\n"
      << "template_y_size = 12\n"
      << "vt_shift_match = 4\n"
      << "pc_dim_xy = 30\n";
    return s.str();
}

}  // namespace ratslam::daemon_test
