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
    // Starts RATSLAMD_EXE --config CONFIG with `env` added to the environment.
    DaemonProcess(const fs::path& config, const fs::path& stderr_file, const std::map<std::string, std::string>& env);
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

// Runs ratslamd to its end; the exit status, with stderr in `stderr_file`.
int run_daemon(const fs::path& config, const fs::path& stderr_file,
               const std::map<std::string, std::string>& env = {}, int timeout_ms = 600000);

std::string read_text(const fs::path& file);
void write_text(const fs::path& file, const std::string& text);

// A config for the simulator's loop scenario with engine keys that suit its 64x48 frames.
std::string sim_config(const fs::path& state, double rate, double snapshot_interval_s);

}  // namespace ratslam::daemon_test
