#include "daemon_config.hpp"

#include <cmath>
#include <limits>
#include <sstream>
#include <string_view>

#include <toml++/toml.h>

#include "ratslam_drivers/v4l2_camera.hpp"
#include "ratslam_io/files.hpp"

namespace ratslam::daemon {
namespace {

constexpr std::string_view kTable = "daemon";

std::string where(const std::string& file, const toml::node& node, std::string_view key) {
    return file + ":" + std::to_string(node.source().begin.line) + ": key '" + std::string(key) + "': ";
}

// Blanks the [daemon] table's lines (keeping the line count, so that the
// engine parser's errors still name the right lines) for io's parser, which
// knows only the engine's tables. A table runs to the next header line.
std::string without_daemon_table(const std::string& text) {
    std::istringstream in(text);
    std::string out, line;
    bool inside = false;
    while (std::getline(in, line)) {
        const std::size_t first = line.find_first_not_of(" \t");
        if (first != std::string::npos && line[first] == '[') {
            const std::size_t close = line.find(']', first);
            std::string name = close == std::string::npos ? "" : line.substr(first + 1, close - first - 1);
            const std::size_t a = name.find_first_not_of(" \t"), b = name.find_last_not_of(" \t");
            name = a == std::string::npos ? "" : name.substr(a, b - a + 1);
            inside = name == kTable;
        }
        if (!inside) out += line;
        out += '\n';
    }
    return out;
}

bool get_string(const toml::node& n, const std::string& file, std::string_view key, std::string& out,
                std::string& error) {
    const auto v = n.value<std::string>();
    if (!v || !n.is_string()) {
        error = where(file, n, key) + "expected a string";
        return false;
    }
    out = *v;
    return true;
}

bool get_real(const toml::node& n, const std::string& file, std::string_view key, double min, bool min_exclusive,
              double& out, std::string& error) {
    const auto v = n.value<double>();
    const bool ok = v && (n.is_floating_point() || n.is_integer()) && std::isfinite(*v) &&
                    (min_exclusive ? *v > min : *v >= min);
    if (!ok) {
        error = where(file, n, key) + "expected a number " + (min_exclusive ? "> " : ">= ") + std::to_string(min);
        return false;
    }
    out = *v;
    return true;
}

bool get_int(const toml::node& n, const std::string& file, std::string_view key, std::int64_t min,
             std::int64_t max, std::int64_t& out, std::string& error) {
    const auto v = n.value<std::int64_t>();
    if (!n.is_integer() || !v || *v < min || *v > max) {
        error = where(file, n, key) + "expected an integer in [" + std::to_string(min) + ", " +
                std::to_string(max) + "]";
        return false;
    }
    out = *v;
    return true;
}

bool get_source(const toml::node& n, const std::string& file, SourceKind& out, std::string& error) {
    std::string s;
    if (!get_string(n, file, "source", s, error)) return false;
    if (s == "dataset") out = SourceKind::kDataset;
    else if (s == "sim") out = SourceKind::kSim;
    else if (s == "camera") out = SourceKind::kCamera;
    else {
        error = where(file, n, "source") + "expected \"dataset\", \"sim\" or \"camera\", got \"" + s + "\"";
        return false;
    }
    return true;
}

// One key of the [daemon] table into `c`.
bool assign(std::string_view key, const toml::node& n, const std::string& file, DaemonConfig& c,
            std::string& error) {
    std::int64_t i = 0;
    if (key == "state_directory") return get_string(n, file, key, c.state_directory, error);
    if (key == "snapshot_interval_s") return get_real(n, file, key, 0.0, true, c.snapshot_interval_s, error);
    if (key == "snapshots_kept") {
        if (!get_int(n, file, key, 1, 1000, i, error)) return false;
        c.snapshots_kept = static_cast<int>(i);
        return true;
    }
    if (key == "robot_id") {
        if (!get_int(n, file, key, 0, std::numeric_limits<std::uint16_t>::max(), i, error)) return false;
        c.robot_id = static_cast<std::uint16_t>(i);
        return true;
    }
    if (key == "source") return get_source(n, file, c.source, error);
    if (key == "dataset") return get_string(n, file, key, c.dataset, error);
    if (key == "scenario") return get_string(n, file, key, c.scenario, error);
    if (key == "run") return get_string(n, file, key, c.run, error);
    if (key == "seed") {
        if (!get_int(n, file, key, 0, std::numeric_limits<std::int64_t>::max(), i, error)) return false;
        c.seed = static_cast<std::uint64_t>(i);
        return true;
    }
    if (key == "rate") return get_real(n, file, key, 0.0, false, c.rate, error);
    if (key == "camera_device") return get_string(n, file, key, c.camera_device, error);
    if (key == "camera_format") {
        drivers::PixelFormat format{};
        if (!get_string(n, file, key, c.camera_format, error)) return false;
        if (!drivers::parse_pixel_format(c.camera_format, format)) {
            error = where(file, n, key) + "unknown pixel format \"" + c.camera_format + "\"";
            return false;
        }
        return true;
    }
    if (key == "camera_width" || key == "camera_height") {
        if (!get_int(n, file, key, 16, 8192, i, error)) return false;
        (key == "camera_width" ? c.camera_width : c.camera_height) = static_cast<int>(i);
        return true;
    }
    if (key == "odometry") {
        std::string s;
        if (!get_string(n, file, key, s, error)) return false;
        if (s != "wheel" && s != "visual") {
            error = where(file, n, key) + "expected \"wheel\" or \"visual\", got \"" + s + "\"";
            return false;
        }
        c.visual_odometry = s == "visual";
        return true;
    }
    error = where(file, n, key) + "unknown key in table [daemon]";
    return false;
}

// The keys a source needs, checked once the whole table is read.
bool check_required(const std::string& file, const DaemonConfig& c, std::string& error) {
    const char* missing = nullptr;
    if (c.state_directory.empty()) missing = "state_directory";
    else if (c.source == SourceKind::kDataset && c.dataset.empty()) missing = "dataset";
    if (missing == nullptr) return true;
    error = file + ": key '" + missing + "': required in table [daemon]";
    return false;
}

bool read_daemon_table(const toml::table& root, const std::string& file, DaemonConfig& c, std::string& error) {
    const toml::node* node = root.get(kTable);
    if (node == nullptr) {
        error = file + ": no [daemon] table";
        return false;
    }
    const toml::table* table = node->as_table();
    if (table == nullptr) {
        error = where(file, *node, kTable) + "expected a table";
        return false;
    }
    // toml++ iterates in key order; report the first problem in file order.
    std::size_t first_line = std::numeric_limits<std::size_t>::max();
    for (const auto& [key, value] : *table) {
        std::string message;
        if (!assign(key.str(), value, file, c, message) && key.source().begin.line < first_line) {
            first_line = key.source().begin.line;
            error = message;
        }
    }
    return first_line == std::numeric_limits<std::size_t>::max() && check_required(file, c, error);
}

}  // namespace

bool load_daemon_config(const std::string& path, DaemonConfig& out, std::string& error) {
    std::string text;
    if (!io::read_file(path, text, error)) return false;
    toml::table root;
    try {
        root = toml::parse(text, std::string_view(path));
    } catch (const toml::parse_error& e) {
        error = path + ":" + std::to_string(e.source().begin.line) + ": " + std::string(e.description());
        return false;
    }
    DaemonConfig c;
    if (!read_daemon_table(root, path, c, error)) return false;
    if (!io::parse_config_toml(without_daemon_table(text), path, c.engine, error)) return false;
    out = std::move(c);
    return true;
}

}  // namespace ratslam::daemon
