// Helpers shared by the simulator tests.
#pragma once

#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>
#include <vector>

#include <unistd.h>

namespace simtest {

// Where temporary directories go: $TMPDIR if set, else /dev/shm when it is a
// writable directory (the tests write and delete thousands of small frame
// files, which is much faster in memory), else /tmp.
inline std::string temp_base() {
    const char* env = std::getenv("TMPDIR");
    if (env != nullptr && *env != '\0') return env;
    if (::access("/dev/shm", W_OK | X_OK) == 0) return "/dev/shm";
    return "/tmp";
}

// A fresh directory under temp_base(), removed at the end of the scope.
class TempDir {
public:
    TempDir() {
        std::string templ = temp_base() + "/sim_test_XXXXXX";
        std::vector<char> buf(templ.begin(), templ.end());
        buf.push_back('\0');
        const char* p = ::mkdtemp(buf.data());
        path_ = p != nullptr ? p : "";
    }
    ~TempDir() {
        std::error_code ec;
        if (!path_.empty()) std::filesystem::remove_all(path_, ec);
    }
    TempDir(const TempDir&) = delete;
    TempDir& operator=(const TempDir&) = delete;
    const std::string& path() const { return path_; }
    std::string operator/(const std::string& name) const { return path_ + "/" + name; }

private:
    std::string path_;
};

inline std::string read_file(const std::string& path) {
    std::ifstream in(path, std::ios::binary);
    std::ostringstream ss;
    ss << in.rdbuf();
    return ss.str();
}

struct Csv {
    std::string header;
    std::vector<std::vector<double>> rows;
};

inline Csv parse_csv(const std::string& text) {
    Csv c;
    std::istringstream in(text);
    std::string line;
    std::getline(in, c.header);
    while (std::getline(in, line)) {
        if (line.empty()) continue;
        std::vector<double> row;
        std::istringstream ls(line);
        std::string cell;
        while (std::getline(ls, cell, ',')) row.push_back(std::strtod(cell.c_str(), nullptr));
        c.rows.push_back(row);
    }
    return c;
}

inline Csv read_csv(const std::string& path) { return parse_csv(read_file(path)); }

}  // namespace simtest
