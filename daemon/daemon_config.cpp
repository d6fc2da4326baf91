#include "daemon_config.hpp"

#include <cmath>
#include <cstdio>
#include <limits>
#include <sstream>
#include <string_view>
#include <vector>

#include <toml++/toml.h>

#include "ratslam_drivers/v4l2_camera.hpp"
#include "ratslam_io/files.hpp"

namespace ratslam::daemon {
namespace {

constexpr std::string_view kTable = "daemon";
constexpr std::string_view kEncoders = "encoders";
constexpr std::string_view kCompass = "compass";
constexpr std::string_view kFleet = "fleet";

std::string where(const std::string& file, const toml::node& node, std::string_view key) {
    return file + ":" + std::to_string(node.source().begin.line) + ": key '" + std::string(key) + "': ";
}

// Blanks the daemon's tables' lines ([daemon], [encoders], [compass]; keeping
// the line count, so that the engine parser's errors still name the right
// lines) for io's parser, which knows only the engine's tables. A table runs
// to the next header line.
std::string without_daemon_tables(const std::string& text) {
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
            inside = name == kTable || name == kEncoders || name == kCompass || name == kFleet;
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

bool get_bool(const toml::node& n, const std::string& file, std::string_view key, bool& out, std::string& error) {
    if (!n.is_boolean()) {
        error = where(file, n, key) + "expected true or false";
        return false;
    }
    out = *n.value<bool>();
    return true;
}

// A string that must be one of `names`; its index in `index`.
template <std::size_t N>
bool get_choice(const toml::node& n, const std::string& file, std::string_view key, const char* const (&names)[N],
                std::size_t& index, std::string& error) {
    std::string s;
    if (!get_string(n, file, key, s, error)) return false;
    for (std::size_t i = 0; i < N; ++i)
        if (s == names[i]) {
            index = i;
            return true;
        }
    std::string expected;
    for (std::size_t i = 0; i < N; ++i) expected += std::string(i == 0 ? "" : i + 1 == N ? " or " : ", ") + "\"" + names[i] + "\"";
    error = where(file, n, key) + "expected " + expected + ", got \"" + s + "\"";
    return false;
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

// One key of the [encoders] table.
bool assign_encoders(std::string_view key, const toml::node& n, const std::string& file, EncodersConfig& e,
                     std::string& error) {
    std::int64_t i = 0;
    std::size_t choice = 0;
    drivers::WheelGeometry& g = e.geometry;
    if (key == "backend") {
        static const char* const names[] = {"none", "gpiod", "can"};
        if (!get_choice(n, file, key, names, choice, error)) return false;
        e.backend = static_cast<EncoderBackend>(choice);
        return true;
    }
    if (key == "counts_per_revolution") return get_real(n, file, key, 0.0, true, g.counts_per_revolution, error);
    if (key == "wheel_radius_m") return get_real(n, file, key, 0.0, true, g.wheel_radius_m, error);
    if (key == "track_width_m") return get_real(n, file, key, 0.0, true, g.track_width_m, error);
    if (key == "left_reversed") return get_bool(n, file, key, g.left_reversed, error);
    if (key == "right_reversed") return get_bool(n, file, key, g.right_reversed, error);
    if (key == "gpio_chip") return get_string(n, file, key, e.gpio.chip, error);
    if (key == "gpio_lines") {
        const toml::array* lines = n.as_array();
        if (lines == nullptr || lines->size() != e.gpio.offsets.size()) {
            error = where(file, n, key) + "expected 4 line offsets: [left A, left B, right A, right B]";
            return false;
        }
        for (std::size_t k = 0; k < lines->size(); ++k) {
            if (!get_int(*lines->get(k), file, key, 0, 65535, i, error)) return false;
            e.gpio.offsets[k] = static_cast<unsigned>(i);
        }
        return true;
    }
    if (key == "can_interface") return get_string(n, file, key, e.can.interface, error);
    if (key == "can_extended") {
        if (!get_bool(n, file, key, e.can.left.extended, error)) return false;
        e.can.right.extended = e.can.left.extended;
        return true;
    }
    if (key == "can_left_id" || key == "can_right_id") {  // the range is checked with can_extended known
        if (!get_int(n, file, key, 0, 0x1FFFFFFF, i, error)) return false;
        (key == "can_left_id" ? e.can.left : e.can.right).id = static_cast<std::uint32_t>(i);
        return true;
    }
    if (key == "can_left_offset" || key == "can_right_offset") {
        if (!get_int(n, file, key, 0, 7, i, error)) return false;
        (key == "can_left_offset" ? e.can.left : e.can.right).offset = static_cast<unsigned>(i);
        return true;
    }
    if (key == "can_width") {
        if (!get_int(n, file, key, 1, 4, i, error)) return false;
        e.can.left.width = e.can.right.width = static_cast<unsigned>(i);
        return true;
    }
    if (key == "can_byte_order") {
        static const char* const names[] = {"little", "big"};
        if (!get_choice(n, file, key, names, choice, error)) return false;
        e.can.left.big_endian = e.can.right.big_endian = choice == 1;
        return true;
    }
    if (key == "can_signed") {
        if (!get_bool(n, file, key, e.can.left.is_signed, error)) return false;
        e.can.right.is_signed = e.can.left.is_signed;
        return true;
    }
    if (key == "can_counter") {
        static const char* const names[] = {"running", "delta"};
        if (!get_choice(n, file, key, names, choice, error)) return false;
        e.can.left.is_delta = e.can.right.is_delta = choice == 1;
        return true;
    }
    error = where(file, n, key) + "unknown key in table [encoders]";
    return false;
}

// One key of the [compass] table.
bool assign_compass(std::string_view key, const toml::node& n, const std::string& file, CompassConfig& c,
                    std::string& error) {
    std::size_t choice = 0;
    if (key == "chip") {
        static const char* const names[] = {"none", "hmc5883l", "qmc5883l"};
        if (!get_choice(n, file, key, names, choice, error)) return false;
        c.enabled = choice != 0;
        c.chip = choice == 2 ? drivers::CompassChip::kQmc5883l : drivers::CompassChip::kHmc5883l;
        return true;
    }
    if (key == "i2c_bus") return get_string(n, file, key, c.i2c_bus, error);
    if (key == "address") {  // checked against the chip once the table is read
        std::int64_t i = 0;
        return get_int(n, file, key, 0x03, 0x77, i, error);
    }
    if (key == "hard_iron_x" || key == "hard_iron_y") {
        const auto v = n.value<double>();
        if (!(n.is_floating_point() || n.is_integer()) || !v || !std::isfinite(*v)) {
            error = where(file, n, key) + "expected a number (gauss)";
            return false;
        }
        (key == "hard_iron_x" ? c.hard_iron.x : c.hard_iron.y) = *v;
        return true;
    }
    if (key == "fusion_gain_per_s") return get_real(n, file, key, 0.0, false, c.fusion_gain_per_s, error);
    if (key == "z_down") return get_bool(n, file, key, c.z_down, error);
    error = where(file, n, key) + "unknown key in table [compass]";
    return false;
}

// One key of the [fleet] table.
bool assign_fleet(std::string_view key, const toml::node& n, const std::string& file, FleetConfig& f,
                  std::string& error) {
    std::int64_t i = 0;
    if (key == "enabled") return get_bool(n, file, key, f.enabled, error);
    if (key == "port") {
        if (!get_int(n, file, key, 1, 65535, i, error)) return false;
        f.port = static_cast<std::uint16_t>(i);
        return true;
    }
    if (key == "multicast") return get_bool(n, file, key, f.multicast, error);
    if (key == "multicast_group") return get_string(n, file, key, f.multicast_group, error);
    if (key == "multicast_interface") return get_string(n, file, key, f.multicast_interface, error);
    if (key == "peers") {
        const toml::array* peers = n.as_array();
        if (peers == nullptr) {
            error = where(file, n, key) + "expected an array of \"a.b.c.d:port\" strings";
            return false;
        }
        f.peers.clear();
        for (const toml::node& p : *peers) {
            const auto v = p.value<std::string>();
            if (!v || !p.is_string()) {
                error = where(file, n, key) + "expected an array of \"a.b.c.d:port\" strings";
                return false;
            }
            f.peers.push_back(*v);
        }
        return true;
    }
    if (key == "key_file") return get_string(n, file, key, f.key_file, error);
    if (key == "key_credential") return get_string(n, file, key, f.key_credential, error);
    if (key == "merge_matches") {
        if (!get_int(n, file, key, 1, 1000, i, error)) return false;
        f.merge_matches = static_cast<int>(i);
        return true;
    }
    if (key == "confirm_m") return get_real(n, file, key, 0.0, false, f.confirm_m, error);
    if (key == "confirm_compass_m") return get_real(n, file, key, 0.0, false, f.confirm_compass_m, error);
    if (key == "merge_compass_deg") {
        if (!get_real(n, file, key, 0.0, false, f.merge_compass_deg, error)) return false;
        if (f.merge_compass_deg <= 180.0) return true;
        error = where(file, n, key) + "expected degrees in 0..180";
        return false;
    }
    if (key == "confirm_gap_m") return get_real(n, file, key, 0.0, false, f.confirm_gap_m, error);
    if (key == "look_back_per_tick") {
        if (!get_int(n, file, key, 0, 100000, i, error)) return false;
        f.look_back_per_tick = static_cast<int>(i);
        return true;
    }
    if (key == "evidence_templates_per_frame") {
        if (!get_int(n, file, key, 0, 100000000, i, error)) return false;
        f.evidence_templates_per_frame = static_cast<int>(i);
        return true;
    }
    if (key == "rate_bytes_per_s") return get_real(n, file, key, 0.0, true, f.rate_bytes_per_s, error);
    if (key == "max_peers") {
        if (!get_int(n, file, key, 1, 64, i, error)) return false;
        f.max_peers = static_cast<int>(i);
        return true;
    }
    error = where(file, n, key) + "unknown key in table [fleet]";
    return false;
}

using AssignFn = bool (*)(std::string_view, const toml::node&, const std::string&, void*, std::string&);

// Reads table `name` of `root` key by key through `assign`; `present` says
// whether it was there (a missing optional table keeps the defaults). The
// first problem in file order is reported: toml++ iterates in key order.
bool read_table(const toml::table& root, const std::string& file, std::string_view name, AssignFn assign,
                void* target, bool& present, std::string& error) {
    const toml::node* node = root.get(name);
    present = node != nullptr;
    if (node == nullptr) return true;
    const toml::table* table = node->as_table();
    if (table == nullptr) {
        error = where(file, *node, name) + "expected a table";
        return false;
    }
    std::size_t first_line = std::numeric_limits<std::size_t>::max();
    for (const auto& [key, value] : *table) {
        std::string message;
        if (!assign(key.str(), value, file, target, message) && key.source().begin.line < first_line) {
            first_line = key.source().begin.line;
            error = message;
        }
    }
    return first_line == std::numeric_limits<std::size_t>::max();
}

// "FILE:LINE: key 'KEY': " for a key of `table` (line of the key, or of the
// table when the key is missing).
std::string where_key(const toml::table& root, const std::string& file, std::string_view table, std::string_view key) {
    const toml::node* t = root.get(table);
    const toml::node* k = t != nullptr && t->is_table() ? t->as_table()->get(key) : nullptr;
    if (k != nullptr) return where(file, *k, key);
    if (t != nullptr) return where(file, *t, key);
    return file + ": key '" + std::string(key) + "': ";
}

// The keys a source needs, and the rules between keys and tables, checked
// once every table is read.
bool check_together(const toml::table& root, const std::string& file, DaemonConfig& c, std::string& error) {
    const char* missing = nullptr;
    if (c.state_directory.empty()) missing = "state_directory";
    else if (c.source == SourceKind::kDataset && c.dataset.empty()) missing = "dataset";
    if (missing != nullptr) {
        error = file + ": key '" + missing + "': required in table [daemon]";
        return false;
    }
    const toml::table* daemon = root.get(kTable)->as_table();
    const bool odometry_given = daemon->get("odometry") != nullptr;
    const EncodersConfig& e = c.encoders;
    const bool encoders = e.backend != EncoderBackend::kNone;
    if (encoders) {
        if (c.source != SourceKind::kCamera) {
            error = where_key(root, file, kEncoders, "backend") +
                    "encoders are read with source = \"camera\" only (a recording has its own odometry)";
            return false;
        }
        if (c.visual_odometry) {
            error = where_key(root, file, kTable, "odometry") + "\"visual\" while [encoders] has a backend: choose one";
            return false;
        }
        const toml::table* table = root.get(kEncoders)->as_table();
        std::vector<const char*> required = {"counts_per_revolution", "wheel_radius_m", "track_width_m"};
        if (e.backend == EncoderBackend::kCan) {
            required.push_back("can_left_id");
            required.push_back("can_right_id");
        }
        for (const char* key : required)
            if (table->get(key) == nullptr) {
                error = where_key(root, file, kEncoders, key) + "required in table [encoders] with backend = \"" +
                        (e.backend == EncoderBackend::kCan ? "can" : "gpiod") + "\"";
                return false;
            }
        if (e.backend == EncoderBackend::kCan) {
            const std::uint32_t max_id = e.can.left.extended ? 0x1FFFFFFF : 0x7FF;
            for (const char* key : {"can_left_id", "can_right_id"}) {
                const drivers::CanCounterField& f = key[4] == 'l' ? e.can.left : e.can.right;
                if (f.id > max_id) {
                    error = where_key(root, file, kEncoders, key) + "id " + std::to_string(f.id) + " exceeds " +
                            (e.can.left.extended ? "29" : "11 (set can_extended = true for 29-bit ids)") + " bits";
                    return false;
                }
            }
            for (const char* key : {"can_left_offset", "can_right_offset"}) {
                const drivers::CanCounterField& f = key[4] == 'l' ? e.can.left : e.can.right;
                if (f.offset + f.width > 8) {
                    error = where_key(root, file, kEncoders, key) + "offset " + std::to_string(f.offset) +
                            " + can_width " + std::to_string(f.width) + " exceeds the 8-byte payload";
                    return false;
                }
            }
        }
    } else if (c.source == SourceKind::kCamera && !c.visual_odometry) {
        if (odometry_given) {
            error = where_key(root, file, kTable, "odometry") +
                    "\"wheel\" with a camera needs [encoders] backend = \"gpiod\" or \"can\"";
            return false;
        }
        c.visual_odometry = true;  // unset: a camera without encoders maps with visual odometry
    }
    if (c.fleet.enabled) {
        // The key never comes from the command line: a file or a credential, exactly one.
        if (c.fleet.key_file.empty() == c.fleet.key_credential.empty()) {
            error = where_key(root, file, kFleet, "key_file") +
                    "the fleet's key: give exactly one of key_file and key_credential";
            return false;
        }
        if (!c.fleet.multicast && c.fleet.peers.empty()) {
            error = where_key(root, file, kFleet, "peers") + "without multicast the peers must be listed";
            return false;
        }
    }
    if (c.compass.enabled) {
        // With encoders it corrects their rotation; with visual odometry it
        // gives the templates their heading.
        if (c.source != SourceKind::kCamera) {
            error = where_key(root, file, kCompass, "chip") +
                    "a compass is read with source = \"camera\" only (a recording has its own, compass.csv)";
            return false;
        }
        const toml::node* address = root.get(kCompass)->as_table()->get("address");
        const std::int64_t fixed = c.compass.chip == drivers::CompassChip::kQmc5883l ? 0x0D : 0x1E;
        if (address != nullptr && *address->value<std::int64_t>() != fixed) {
            char hex[8];
            std::snprintf(hex, sizeof hex, "0x%02X", static_cast<unsigned>(fixed));
            error = where(file, *address, "address") + "the " +
                    (fixed == 0x0D ? "QMC5883L" : "HMC5883L") + " answers at " + hex + " only";
            return false;
        }
    }
    return true;
}

template <typename T, bool (*F)(std::string_view, const toml::node&, const std::string&, T&, std::string&)>
bool assign_into(std::string_view key, const toml::node& n, const std::string& file, void* target, std::string& error) {
    return F(key, n, file, *static_cast<T*>(target), error);
}

bool read_daemon_tables(const toml::table& root, const std::string& file, DaemonConfig& c, std::string& error) {
    bool present = false;
    if (!read_table(root, file, kTable, assign_into<DaemonConfig, assign>, &c, present, error)) return false;
    if (!present) {
        error = file + ": no [daemon] table";
        return false;
    }
    return read_table(root, file, kEncoders, assign_into<EncodersConfig, assign_encoders>, &c.encoders, present,
                      error) &&
           read_table(root, file, kCompass, assign_into<CompassConfig, assign_compass>, &c.compass, present, error) &&
           read_table(root, file, kFleet, assign_into<FleetConfig, assign_fleet>, &c.fleet, present, error) &&
           check_together(root, file, c, error);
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
    if (!read_daemon_tables(root, path, c, error)) return false;
    if (!io::parse_config_toml(without_daemon_tables(text), path, c.engine, error)) return false;
    out = std::move(c);
    return true;
}

}  // namespace ratslam::daemon
