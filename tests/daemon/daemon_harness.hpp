// Running ratslamd as a child process in tests: its stderr captured to a file,
// an AF_UNIX datagram socket standing in for systemd's notification socket.
#pragma once

#include <sys/types.h>

#include <filesystem>
#include <map>
#include <string>
#include <vector>

namespace ratslam::daemon_test {

namespace fs = std::filesystem;

// A fresh temporary directory, removed on destruction.
class TempDir {
public:
    TempDir();
    ~TempDir();
    TempDir(const TempDir&) = delete;
    TempDir& operator=(const TempDir&) = delete;
    const fs::path& path() const { return path_; }
    fs::path operator/(const std::string& name) const { return path_ / name; }

private:
    fs::path path_;
};

// systemd's side of sd_notify: a bound datagram socket.
class NotifySocket {
public:
    explicit NotifySocket(const fs::path& path);
    ~NotifySocket();
    NotifySocket(const NotifySocket&) = delete;
    NotifySocket& operator=(const NotifySocket&) = delete;
    const std::string& path() const { return path_; }
    // The next message, or "" after `timeout_ms` without one.
    std::string receive(int timeout_ms);

private:
    std::string path_;
    int fd_ = -1;
};

class DaemonProcess {
public:
    // Starts RATSLAMD_EXE --config CONFIG with `env` added to the environment,
    // inside the network namespace `network_namespace` (a /run/netns path) if one is named.
    DaemonProcess(const fs::path& config, const fs::path& stderr_file, const std::map<std::string, std::string>& env,
                  const std::string& network_namespace = "");
    ~DaemonProcess();  // kills it if still running
    DaemonProcess(const DaemonProcess&) = delete;
    DaemonProcess& operator=(const DaemonProcess&) = delete;
    void signal(int sig) const;
    // The exit status (128 + signal if killed); -1 if it did not end within `timeout_ms`.
    int wait(int timeout_ms);
    bool running();

private:
    pid_t pid_ = -1;
    int status_ = -1;
};

// A local network of its own for daemons on one machine, as robots share one
// Wi-Fi: a network namespace per host, each with an `eth0` (10.77.0.N/24, N
// from 1) on a bridge that floods multicast, the bridge in a namespace of its
// own. So several daemons can bind the same port and find each other by
// multicast, which loopback cannot give them (one port, one address). Needs
// CAP_NET_ADMIN and iproute2's `ip`; ok() says whether it was made.
class VirtualLan {
public:
    explicit VirtualLan(int hosts);
    ~VirtualLan();  // deletes the namespaces, and with them the links
    VirtualLan(const VirtualLan&) = delete;
    VirtualLan& operator=(const VirtualLan&) = delete;
    bool ok() const { return ok_; }
    const std::string& error() const { return error_; }  // the command that failed
    std::string host_namespace(int host) const;           // "/run/netns/..." for DaemonProcess
    static std::string address(int host) { return "10.77.0." + std::to_string(host + 1); }

private:
    bool run(const std::string& command);
    std::string prefix_;
    std::vector<std::string> namespaces_;
    bool ok_ = false;
    std::string error_;
};

// Runs ratslamd to its end; the exit status, with stderr in `stderr_file`.
int run_daemon(const fs::path& config, const fs::path& stderr_file,
               const std::map<std::string, std::string>& env = {}, int timeout_ms = 600000);

std::string read_text(const fs::path& file);
void write_text(const fs::path& file, const std::string& text);

// A config for the simulator's loop scenario with engine keys that suit its 64x48 frames.
std::string sim_config(const fs::path& state, double rate, double snapshot_interval_s);

}  // namespace ratslam::daemon_test
