#include "ratslam_io/config.hpp"

#include <charconv>
#include <climits>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <fstream>
#include <limits>
#include <ostream>
#include <sstream>
#include <system_error>
#include <vector>

#include <toml++/toml.h>

#include "ratslam_io/files.hpp"
#include "text_util.hpp"

namespace ratslam::io {

namespace {

// ---------------------------------------------------------------------------
// Field accessors: one function per field, instantiated from a member pointer.

template <auto Member>
auto& lv_field(Config& c) {
    return c.params.lv.*Member;
}
template <auto Member>
auto& pc_field(Config& c) {
    return c.params.pc.*Member;
}
template <auto Member>
auto& em_field(Config& c) {
    return c.params.em.*Member;
}
template <auto Member>
auto& vo_field(Config& c) {
    return c.params.vo.*Member;
}
std::string& topic_root_field(Config& c) { return c.general.topic_root; }

constexpr double kInf = std::numeric_limits<double>::infinity();
constexpr double kIntMax = static_cast<double>(INT_MAX);
constexpr double kU32Max = static_cast<double>(UINT32_MAX);

constexpr std::string_view kGeneral = "general";
constexpr std::string_view kRatslam = "ratslam";
constexpr std::string_view kVo = "visual_odometry";
constexpr std::string_view kDraw = "draw";

enum Flags : unsigned { kNone = 0, kExclusive = 1, kMinusOne = 2, kOurs = 4 };

constexpr ConfigKey int_key(std::string_view name, std::string_view section, IntField f,
                            double min, double max, std::string_view meaning,
                            unsigned flags = kNone) {
    return ConfigKey{name,     section, FieldRef{f},          min, max, (flags & kExclusive) != 0,
                     (flags & kMinusOne) != 0, (flags & kOurs) != 0, meaning};
}
constexpr ConfigKey u32_key(std::string_view name, std::string_view section, U32Field f,
                            double min, std::string_view meaning, unsigned flags = kNone) {
    return ConfigKey{name,  section, FieldRef{f}, min, kU32Max, false, false,
                     (flags & kOurs) != 0, meaning};
}
constexpr ConfigKey real_key(std::string_view name, std::string_view section, RealField f,
                             double min, double max, std::string_view meaning,
                             unsigned flags = kNone) {
    return ConfigKey{name,  section, FieldRef{f}, min, max, (flags & kExclusive) != 0, false,
                     (flags & kOurs) != 0, meaning};
}
constexpr ConfigKey string_key(std::string_view name, std::string_view section, StringField f,
                               std::string_view meaning) {
    return ConfigKey{name, section, FieldRef{f}, 0, 0, false, false, false, meaning};
}
constexpr ConfigKey draw_key(std::string_view name) {
    return ConfigKey{name,  kDraw, FieldRef{}, 0, 0, false, false, false,
                     "OpenRatSLAM graphics; accepted and ignored"};
}

using LV = LocalViewParams;
using PC = PoseCellParams;
using EM = ExperienceMapParams;
using VO = VisualOdometryParams;

// The one table of configuration keys.
const ConfigKey kKeys[] = {
    string_key("topic_root", kGeneral, &topic_root_field,
               "prefix of the ROS topics (used when reading ROS bags)"),

    // Local view.
    int_key("image_crop_x_min", kRatslam, &lv_field<&LV::image_crop_x_min>, 0, kIntMax,
            "crop window for templates: first column (pixels)"),
    int_key("image_crop_x_max", kRatslam, &lv_field<&LV::image_crop_x_max>, 1, kIntMax,
            "crop window: end column, exclusive (-1 = image width)", kMinusOne),
    int_key("image_crop_y_min", kRatslam, &lv_field<&LV::image_crop_y_min>, 0, kIntMax,
            "crop window: first row (pixels)"),
    int_key("image_crop_y_max", kRatslam, &lv_field<&LV::image_crop_y_max>, 1, kIntMax,
            "crop window: end row, exclusive (-1 = image height)", kMinusOne),
    int_key("template_x_size", kRatslam, &lv_field<&LV::template_x_size>, 1, kIntMax,
            "template width in cells (block average of the crop)"),
    int_key("template_y_size", kRatslam, &lv_field<&LV::template_y_size>, 1, kIntMax,
            "template height in cells"),
    int_key("vt_shift_match", kRatslam, &lv_field<&LV::vt_shift_match>, 0, kIntMax,
            "largest template shift tried when matching (cells; forward camera)"),
    int_key("vt_step_match", kRatslam, &lv_field<&LV::vt_step_match>, 1, kIntMax,
            "step between the shifts tried (cells)"),
    real_key("vt_match_threshold", kRatslam, &lv_field<&LV::vt_match_threshold>, 0, kInf,
             "mean absolute difference at or below which a template matches"),
    real_key("vt_normalisation", kRatslam, &lv_field<&LV::vt_normalisation>, 0, kInf,
             "global normalisation: target mean of a template (0 = off)"),
    int_key("vt_patch_normalise", kRatslam, &lv_field<&LV::vt_patch_normalise>, 0, kIntMax,
            "patch normalisation half-size p, (2p+1)^2 neighbourhood (0 = off)"),
    real_key("vt_min_patch_normalisation_std", kRatslam,
             &lv_field<&LV::vt_min_patch_normalisation_std>, 0, kInf,
             "patch std below which a cell is set to 0.5"),
    int_key("vt_panoramic", kRatslam, &lv_field<&LV::vt_panoramic>, 0, 1,
            "1 = panoramic camera: circular matching that yields a relative heading"),
    u32_key("vt_max_templates", kRatslam, &lv_field<&LV::vt_max_templates>, 1,
            "capacity of the template arena (see \"When an arena is full\")", kOurs),
    int_key("vt_match_threads", kRatslam, &lv_field<&LV::vt_match_threads>, 0, kMaxMatchThreads,
            "threads that match a frame against the templates, 0 = one per core; the result "
            "does not depend on it (see \"Matching on several threads\")",
            kOurs),
    real_key("vt_peer_match_threshold", kRatslam, &lv_field<&LV::vt_peer_match_threshold>, 0, kInf,
             "vt_match_threshold for a view matched against a peer's templates when merging (0 = "
             "vt_match_threshold; see \"A peer's views under another light\")",
             kOurs),

    // Pose cells.
    int_key("pc_dim_xy", kRatslam, &pc_field<&PC::pc_dim_xy>, 3, kIntMax,
            "pose cell network size in x and y (cells)"),
    int_key("pc_dim_th", kRatslam, &pc_field<&PC::pc_dim_th>, 3, kIntMax,
            "pose cell network size in theta (cells)"),
    int_key("pc_w_e_dim", kRatslam, &pc_field<&PC::pc_w_e_dim>, 1, kIntMax,
            "width of the excitatory Gaussian kernel (cells)"),
    int_key("pc_w_i_dim", kRatslam, &pc_field<&PC::pc_w_i_dim>, 1, kIntMax,
            "width of the inhibitory Gaussian kernel (cells)"),
    real_key("pc_w_e_var", kRatslam, &pc_field<&PC::pc_w_e_var>, 0, kInf,
             "std of the excitatory Gaussian (cells)", kExclusive),
    real_key("pc_w_i_var", kRatslam, &pc_field<&PC::pc_w_i_var>, 0, kInf,
             "std of the inhibitory Gaussian (cells)", kExclusive),
    real_key("pc_global_inhib", kRatslam, &pc_field<&PC::pc_global_inhib>, 0, kInf,
             "global inhibition subtracted from every cell each step"),
    real_key("vt_active_decay", kRatslam, &pc_field<&PC::vt_active_decay>, 0, kInf,
             "growth of a template's decay per consecutive active frame"),
    real_key("pc_vt_inject_energy", kRatslam, &pc_field<&PC::pc_vt_inject_energy>, 0, kInf,
             "energy a known template injects into the pose cells"),
    real_key("pc_vt_restore", kRatslam, &pc_field<&PC::pc_vt_restore>, 0, kInf,
             "per-frame recovery of every template's decay"),
    real_key("pc_cell_x_size", kRatslam, &pc_field<&PC::pc_cell_x_size>, 0, kInf,
             "metres of travel per pose cell", kExclusive),
    real_key("exp_delta_pc_threshold", kRatslam, &pc_field<&PC::exp_delta_pc_threshold>, 0,
             kInf, "pose cell distance beyond which a new experience is created (cells)"),
    int_key("pc_vt_no_inject_newest", kRatslam, &pc_field<&PC::pc_vt_no_inject_newest>, 0,
            kIntMax,
            "the robot's own newest templates that do not inject energy (OpenRatSLAM: 10)",
            kOurs),

    // Experience map.
    real_key("exp_correction", kRatslam, &em_field<&EM::exp_correction>, 0, 1,
             "fraction of a link's disagreement corrected per relaxation pass"),
    int_key("exp_loops", kRatslam, &em_field<&EM::exp_loops>, 0, kIntMax,
            "relaxation passes per frame"),
    real_key("exp_initial_em_deg", kRatslam, &em_field<&EM::exp_initial_em_deg>, -kInf, kInf,
             "initial heading of the experience map (degrees)"),
    u32_key("exp_max_experiences", kRatslam, &em_field<&EM::exp_max_experiences>, 1,
            "capacity of the experience arena (see \"When an arena is full\")", kOurs),
    u32_key("exp_max_links", kRatslam, &em_field<&EM::exp_max_links>, 1,
            "capacity of the link arena (see \"When an arena is full\")", kOurs),
    real_key("exp_closure_gate_m", kRatslam, &em_field<&EM::exp_closure_gate_m>, 0, kInf,
             "loop-closure gate: largest map correction (m) a closure may imply right after "
             "known ground (0 = no gate)",
             kOurs),
    real_key("exp_closure_gate_per_m", kRatslam, &em_field<&EM::exp_closure_gate_per_m>, 0, kInf,
             "loop-closure gate: metres of correction allowed per metre travelled since known ground",
             kOurs),
    int_key("exp_settle_frames", kRatslam, &em_field<&EM::exp_settle_frames>, 0, kIntMax,
            "most frames a switch onto a known experience (and, after a merge, a meeting with a peer's "
            "place) waits for its view to match better (0 = switch at the first match, as OpenRatSLAM)",
            kOurs),
    int_key("exp_settle_patience_frames", kRatslam, &em_field<&EM::exp_settle_patience_frames>, 1, kIntMax,
            "a waiting switch is made once this many frames in a row have matched no better than its best "
            "while its template still matches the view best (1 = at the first such frame)",
            kOurs),
    real_key("exp_doubtful_match", kRatslam, &em_field<&EM::exp_doubtful_match>, 0, kInf,
             "a waiting switch onto one of the robot's own templates whose best view error is still at "
             "least this is doubtful: it waits while its template matches the view best, and is dropped "
             "if the view turns novel or moves on to a template the target does not lead to "
             "(0 = off, as OpenRatSLAM; see \"Doubtful matches\")",
             kOurs),
    real_key("exp_doubtful_peer_m", kRatslam, &em_field<&EM::exp_doubtful_peer_m>, 0, kInf,
             "a waiting switch onto a peer's experience, made while the robot stands on another of that "
             "peer's experiences, is dropped when the robot's dead-reckoned pose at its best match lies "
             "more than this (m) from the target in the map (0 = off; see \"Doubtful matches\")",
             kOurs),
    int_key("exp_stay_on_same_view", kRatslam, &em_field<&EM::exp_stay_on_same_view>, 0, 1,
            "1: while the view still matches the current experience's template, stay on that "
            "experience however far the pose cells move (0 = make another experience of that "
            "template, as OpenRatSLAM)",
            kOurs),
    int_key("exp_step_keeps_travel", kRatslam, &em_field<&EM::exp_step_keeps_travel>, 0, 1,
            "1: a step along the map onto an experience made where its view was first seen keeps the "
            "robot as far past it as its odometry says (forward cameras; 0 = put on it, as OpenRatSLAM)",
            kOurs),
    u32_key("exp_relax_max_updates", kRatslam, &em_field<&EM::exp_relax_max_updates>, 0,
            "most relaxation link updates per frame, 0 = no limit (see \"Relaxation on large maps\")",
            kOurs),
    real_key("exp_peer_correction", kRatslam, &em_field<&EM::exp_peer_correction>, 0, 1,
             "exp_correction for a link between two robots' experiences (joins, closures onto a "
             "peer's place; see docs/fleet.md)",
             kOurs),
    int_key("exp_join_view_turn", kRatslam, &em_field<&EM::exp_join_view_turn>, 0, 1,
            "1: a join between two robots' experiences faces back by the turn between their views "
            "(a forward camera's match shift as a heading; 0 = it faces 0, as eq. 3.23; see docs/fleet.md)",
            kOurs),
    int_key("exp_join_along_track", kRatslam, &em_field<&EM::exp_join_along_track>, 0, 1,
            "1: a merge's join between two robots' experiences spans where along the track their views "
            "place one from the other (0 = zero length, as eq. 3.23; see docs/fleet.md)",
            kOurs),
    int_key("exp_solve_at_rest", kRatslam, &em_field<&EM::exp_solve_at_rest>, 0, 1,
            "1: a map at rest (a recording over, the offline merge, a settled fleet robot, a robot "
            "standing still a second) is solved by least squares after relaxation (0 = relaxation only, as OpenRatSLAM; see "
            "\"Solving the map at rest\")",
            kOurs),
    real_key("exp_solve_sigma_m", kRatslam, &em_field<&EM::exp_solve_sigma_m>, 0, kInf,
             "least-squares solve: how far a robot's own link can be trusted in position (m)",
             kOurs | kExclusive),
    real_key("exp_solve_sigma_deg", kRatslam, &em_field<&EM::exp_solve_sigma_deg>, 0, kInf,
             "least-squares solve: how far a robot's own link can be trusted in facing (degrees)",
             kOurs | kExclusive),
    real_key("exp_solve_peer_sigma_m", kRatslam, &em_field<&EM::exp_solve_peer_sigma_m>, 0, kInf,
             "least-squares solve: how far a link between two robots' experiences can be trusted "
             "in position (m)",
             kOurs | kExclusive),
    real_key("exp_solve_peer_sigma_deg", kRatslam, &em_field<&EM::exp_solve_peer_sigma_deg>, 0, kInf,
             "least-squares solve: how far a link between two robots' experiences can be trusted "
             "in facing (degrees)",
             kOurs | kExclusive),

    // Visual odometry.
    int_key("vtrans_image_x_min", kVo, &vo_field<&VO::vtrans_image_x_min>, 0, kIntMax,
            "translation region: first column (pixels)"),
    int_key("vtrans_image_x_max", kVo, &vo_field<&VO::vtrans_image_x_max>, 1, kIntMax,
            "translation region: end column, exclusive (-1 = image width)", kMinusOne),
    int_key("vtrans_image_y_min", kVo, &vo_field<&VO::vtrans_image_y_min>, 0, kIntMax,
            "translation region: first row (pixels)"),
    int_key("vtrans_image_y_max", kVo, &vo_field<&VO::vtrans_image_y_max>, 1, kIntMax,
            "translation region: end row, exclusive (-1 = image height)", kMinusOne),
    int_key("vrot_image_x_min", kVo, &vo_field<&VO::vrot_image_x_min>, 0, kIntMax,
            "rotation region: first column (pixels)"),
    int_key("vrot_image_x_max", kVo, &vo_field<&VO::vrot_image_x_max>, 1, kIntMax,
            "rotation region: end column, exclusive (-1 = image width)", kMinusOne),
    int_key("vrot_image_y_min", kVo, &vo_field<&VO::vrot_image_y_min>, 0, kIntMax,
            "rotation region: first row (pixels)"),
    int_key("vrot_image_y_max", kVo, &vo_field<&VO::vrot_image_y_max>, 1, kIntMax,
            "rotation region: end row, exclusive (-1 = image height)", kMinusOne),
    real_key("camera_fov_deg", kVo, &vo_field<&VO::camera_fov_deg>, 0, 360,
             "horizontal field of view of the camera (degrees)", kExclusive),
    real_key("camera_hz", kVo, &vo_field<&VO::camera_hz>, 0, kInf,
             "nominal frame rate (OpenRatSLAM's vrot scale; the engine uses frame times)",
             kExclusive),
    real_key("vtrans_scaling", kVo, &vo_field<&VO::vtrans_scaling>, 0, kInf,
             "profile difference -> translation speed factor (fit it to a recording's wheels: `ratslam calibrate-vo`)"),
    real_key("vtrans_max", kVo, &vo_field<&VO::vtrans_max>, 0, kInf,
             "cap on the visual translation speed (m/s)"),
    real_key("compass_gain_per_s", kVo, &vo_field<&VO::compass_gain_per_s>, 0, kInf,
             "with a compass (compass.csv, ratslamd's [compass]), the heading integrated from visual "
             "odometry's turns moves this fraction per second towards the compass's (0 = off; wheels "
             "are fused by the daemon's [compass] fusion_gain_per_s)",
             kOurs),

    // OpenRatSLAM's graphics keys.
    draw_key("enable"),
    draw_key("vt_window_x"),
    draw_key("vt_window_y"),
    draw_key("vt_window_width"),
    draw_key("vt_window_height"),
    draw_key("exp_map_x"),
    draw_key("exp_map_y"),
    draw_key("exp_map_size"),
    draw_key("posecells_x"),
    draw_key("posecells_y"),
    draw_key("posecells_size"),
    draw_key("media_path"),
    draw_key("image_file"),
};

bool is_section(std::string_view s) {
    return s == kGeneral || s == kRatslam || s == kVo || s == kDraw;
}

// Shortest representation that reads back to the same double.
std::string format_real(double v) {
    char buf[64];
    auto res = std::to_chars(buf, buf + sizeof buf, v);
    return std::string(buf, res.ptr);
}

std::string format_limit(double v) {
    return format_real(v);
}

// ---------------------------------------------------------------------------
// Assignment of a value to a key. Each returns "" on success, or the problem
// ("expected ..., got ...").

std::string expected_got(const ConfigKey& key, std::string_view got) {
    std::string m = "expected " + describe_range(key) + ", got '";
    m += got;
    m += "'";
    return m;
}

bool in_range(const ConfigKey& key, double v) {
    if (key.allow_minus_one && v == -1.0) return true;
    if (key.min_exclusive ? !(v > key.min) : !(v >= key.min)) return false;
    return v <= key.max;
}

std::string assign_integer(const ConfigKey& key, long long v, std::string_view shown, Config& c) {
    if (!in_range(key, static_cast<double>(v))) return expected_got(key, shown);
    if (const auto* f = std::get_if<IntField>(&key.field)) {
        (*f)(c) = static_cast<int>(v);
    } else if (const auto* g = std::get_if<U32Field>(&key.field)) {
        (*g)(c) = static_cast<std::uint32_t>(v);
    }
    return {};
}

std::string assign_real(const ConfigKey& key, double v, std::string_view shown, Config& c) {
    if (!std::isfinite(v) || !in_range(key, v)) return expected_got(key, shown);
    (*std::get<RealField>(key.field))(c) = v;
    return {};
}

std::string assign_text(const ConfigKey& key, std::string_view text, Config& c) {
    switch (key.type()) {
        case ValueType::Ignored:
            return {};
        case ValueType::String:
            (*std::get<StringField>(key.field))(c) = std::string(text);
            return {};
        case ValueType::Integer:
        case ValueType::Unsigned32: {
            long long v = 0;
            if (!detail::parse_integer(text, v)) return expected_got(key, text);
            return assign_integer(key, v, text, c);
        }
        case ValueType::Real: {
            double v = 0;
            if (!detail::parse_real(text, v)) return expected_got(key, text);
            return assign_real(key, v, text, c);
        }
    }
    return "internal error: bad key type";
}

std::string toml_shown(const toml::node& node) {
    std::ostringstream os;
    if (node.is_string()) {
        os << *node.value<std::string>();
    } else if (const auto* i = node.as_integer()) {
        os << i->get();
    } else if (const auto* f = node.as_floating_point()) {
        std::string text = format_real(f->get());
        if (text.find_first_of(".eEn") == std::string::npos) text += ".0";  // 3.0, not 3
        os << text;
    } else if (const auto* b = node.as_boolean()) {
        os << (b->get() ? "true" : "false");
    } else {
        os << "a " << node.type();
    }
    return os.str();
}

std::string assign_toml(const ConfigKey& key, const toml::node& node, Config& c) {
    switch (key.type()) {
        case ValueType::Ignored:
            return {};
        case ValueType::String:
            if (const auto* s = node.as_string()) {
                (*std::get<StringField>(key.field))(c) = s->get();
                return {};
            }
            return "expected a string, got '" + toml_shown(node) + "'";
        case ValueType::Integer:
        case ValueType::Unsigned32:
            if (const auto* i = node.as_integer()) {
                return assign_integer(key, static_cast<long long>(i->get()), toml_shown(node), c);
            }
            return expected_got(key, toml_shown(node));
        case ValueType::Real:
            if (const auto* i = node.as_integer()) {
                return assign_real(key, static_cast<double>(i->get()), toml_shown(node), c);
            }
            if (const auto* f = node.as_floating_point()) {
                return assign_real(key, f->get(), toml_shown(node), c);
            }
            return expected_got(key, toml_shown(node));
    }
    return "internal error: bad key type";
}

std::string where(const std::string& name, std::size_t line) {
    return name + ":" + std::to_string(line) + ": ";
}

// Checks that `name` is a key of `section`; returns it, or nullptr with `error` set.
const ConfigKey* lookup(std::string_view name, std::string_view section,
                        const std::string& prefix, std::string& error) {
    const ConfigKey* key = find_config_key(name);
    if (key == nullptr) {
        error = prefix + "unknown key '" + std::string(name) + "' in section [" +
                std::string(section) + "]";
        return nullptr;
    }
    if (key->section != section) {
        error = prefix + "key '" + std::string(name) + "' belongs in section [" +
                std::string(key->section) + "], not [" + std::string(section) + "]";
        return nullptr;
    }
    return key;
}

std::string toml_escape(std::string_view s) {
    std::string out = "\"";
    for (char ch : s) {
        const auto u = static_cast<unsigned char>(ch);
        if (ch == '"' || ch == '\\') {
            out += '\\';
            out += ch;
        } else if (u < 0x20 || u == 0x7f) {
            char buf[8];
            std::snprintf(buf, sizeof buf, "\\u%04x", u);
            out += buf;
        } else {
            out += ch;
        }
    }
    out += '"';
    return out;
}

void write_sections(const Config& config, std::ostream& os, bool toml) {
    bool first = true;
    for (std::string_view section : {kGeneral, kRatslam, kVo}) {
        os << (first ? "" : "\n") << '[' << section << "]\n";
        first = false;
        for (const ConfigKey& key : config_keys()) {
            if (key.section != section) continue;
            std::string value = format_value(key, config);
            if (toml && key.type() == ValueType::String) value = toml_escape(value);
            os << key.name << (toml ? " = " : "=") << value << '\n';
        }
    }
}

}  // namespace

// ---------------------------------------------------------------------------

ValueType ConfigKey::type() const {
    switch (field.index()) {
        case 1:
            return ValueType::Integer;
        case 2:
            return ValueType::Unsigned32;
        case 3:
            return ValueType::Real;
        case 4:
            return ValueType::String;
        default:
            return ValueType::Ignored;
    }
}

std::span<const ConfigKey> config_keys() { return kKeys; }

const ConfigKey* find_config_key(std::string_view name) {
    for (const ConfigKey& key : kKeys) {
        if (key.name == name) return &key;
    }
    return nullptr;
}

bool apply_config_setting(std::string_view setting, Config& out, std::string& error) {
    const std::string prefix = "--set '" + std::string(setting) + "': ";
    const std::size_t eq = setting.find('=');
    const std::string_view name = detail::trim(setting.substr(0, eq));
    if (eq == std::string_view::npos || name.empty()) {
        error = prefix + "expected KEY=VALUE";
        return false;
    }
    const ConfigKey* key = find_config_key(name);
    if (key == nullptr) {
        error = prefix + "unknown key '" + std::string(name) + "'";
        return false;
    }
    if (key->type() == ValueType::Ignored) {
        error = prefix + "key '" + std::string(name) + "' is one of OpenRatSLAM's graphics keys, which are ignored";
        return false;
    }
    Config changed = out;
    const std::string problem = assign_text(*key, detail::trim(setting.substr(eq + 1)), changed);
    if (!problem.empty()) {
        error = prefix + "key '" + std::string(name) + "': " + problem;
        return false;
    }
    out = changed;
    return true;
}

std::string describe_range(const ConfigKey& key) {
    const ValueType type = key.type();
    if (type == ValueType::Ignored) return "anything (ignored)";
    if (type == ValueType::String) return "a string";
    const bool integral = type != ValueType::Real;
    const std::string noun = integral ? "an integer" : "a number";
    const double type_max = type == ValueType::Integer    ? kIntMax
                            : type == ValueType::Unsigned32 ? kU32Max
                                                            : kInf;
    const bool has_min = std::isfinite(key.min);
    const bool has_max = key.max < type_max;
    std::string out;
    if (integral && has_min && has_max && key.max - key.min == 1 && !key.min_exclusive) {
        out = format_limit(key.min) + " or " + format_limit(key.max);
    } else if (has_min && has_max) {
        out = noun + " in " + (key.min_exclusive ? "(" : "[") + format_limit(key.min) + ", " +
              format_limit(key.max) + "]";
    } else if (has_min) {
        out = noun + (key.min_exclusive ? " > " : " >= ") + format_limit(key.min);
    } else if (has_max) {
        out = noun + " <= " + format_limit(key.max);
    } else {
        out = integral ? "an integer" : "a finite number";
    }
    if (key.allow_minus_one) out = "-1 or " + out;
    return out;
}

std::string format_value(const ConfigKey& key, const Config& c) {
    // The accessors take a non-const Config; they only form a reference.
    Config& m = const_cast<Config&>(c);
    switch (key.type()) {
        case ValueType::Integer:
            return std::to_string((*std::get<IntField>(key.field))(m));
        case ValueType::Unsigned32:
            return std::to_string((*std::get<U32Field>(key.field))(m));
        case ValueType::Real: {
            std::string s = format_real((*std::get<RealField>(key.field))(m));
            if (s.find_first_of(".eEn") == std::string::npos) s += ".0";
            return s;
        }
        case ValueType::String:
            return (*std::get<StringField>(key.field))(m);
        case ValueType::Ignored:
            break;
    }
    return {};
}

bool parse_config_ini(std::string_view text, const std::string& name, Config& out,
                      std::string& error) {
    Config c = out;
    std::vector<std::size_t> seen(std::size(kKeys), 0);
    std::string section;
    std::size_t line_no = 0;
    detail::LineReader lines(text);
    std::string_view raw;
    while (lines.next(raw)) {
        ++line_no;
        std::string_view line = detail::trim(raw);
        if (line.empty() || line.front() == '#' || line.front() == ';') continue;
        const std::string prefix = where(name, line_no);
        if (line.front() == '[') {
            if (line.back() != ']') {
                error = prefix + "malformed section header '" + std::string(line) + "'";
                return false;
            }
            const std::string_view s = detail::trim(line.substr(1, line.size() - 2));
            if (!is_section(s)) {
                error = prefix + "unknown section [" + std::string(s) +
                        "] (expected [general], [ratslam], [visual_odometry] or [draw])";
                return false;
            }
            section = std::string(s);
            continue;
        }
        const std::size_t eq = line.find('=');
        if (eq == std::string_view::npos || detail::trim(line.substr(0, eq)).empty()) {
            error = prefix + "malformed line, expected 'key=value' or '[section]', got '" +
                    std::string(line) + "'";
            return false;
        }
        const std::string_view key_name = detail::trim(line.substr(0, eq));
        const std::string_view value = detail::strip_inline_comment(line.substr(eq + 1));
        if (section.empty()) {
            const ConfigKey* k = find_config_key(key_name);
            error = prefix + "key '" + std::string(key_name) + "' outside any section";
            if (k != nullptr) error += " (it belongs in [" + std::string(k->section) + "])";
            return false;
        }
        const ConfigKey* key = lookup(key_name, section, prefix, error);
        if (key == nullptr) return false;
        const auto index = static_cast<std::size_t>(key - kKeys);
        if (seen[index] != 0) {
            error = prefix + "key '" + std::string(key_name) + "': duplicate (first given on line " +
                    std::to_string(seen[index]) + ")";
            return false;
        }
        seen[index] = line_no;
        const std::string problem = assign_text(*key, value, c);
        if (!problem.empty()) {
            error = prefix + "key '" + std::string(key_name) + "': " + problem;
            return false;
        }
    }
    out = std::move(c);
    return true;
}

bool parse_config_toml(std::string_view text, const std::string& name, Config& out,
                       std::string& error) {
    toml::table root;
    try {
        root = toml::parse(text, std::string_view(name));
    } catch (const toml::parse_error& e) {
        error = where(name, e.source().begin.line) + std::string(e.description());
        return false;
    }
    Config c = out;
    // toml++ iterates tables in key order; report the first problem in file order.
    std::size_t error_line = std::numeric_limits<std::size_t>::max();
    auto fail = [&](std::size_t line, std::string message) {
        if (line < error_line) {
            error_line = line;
            error = std::move(message);
        }
    };
    for (const auto& [section_key, section_node] : root) {
        const std::size_t line = section_key.source().begin.line;
        const std::string prefix = where(name, line);
        const std::string_view section = section_key.str();
        const toml::table* table = section_node.as_table();
        if (table == nullptr) {
            std::string m = prefix + "key '" + std::string(section) + "' outside any section";
            if (const ConfigKey* k = find_config_key(section)) {
                m += " (it belongs in [" + std::string(k->section) + "])";
            }
            fail(line, std::move(m));
            continue;
        }
        if (!is_section(section)) {
            fail(line, prefix + "unknown section [" + std::string(section) +
                           "] (expected [general], [ratslam], [visual_odometry] or [draw])");
            continue;
        }
        for (const auto& [key_name, node] : *table) {
            const std::size_t kline = key_name.source().begin.line;
            const std::string kprefix = where(name, kline);
            std::string message;
            const ConfigKey* key = lookup(key_name.str(), section, kprefix, message);
            if (key == nullptr) {
                fail(kline, std::move(message));
                continue;
            }
            const std::string problem = assign_toml(*key, node, c);
            if (!problem.empty()) {
                fail(kline, kprefix + "key '" + std::string(key_name.str()) + "': " + problem);
            }
        }
    }
    if (error_line != std::numeric_limits<std::size_t>::max()) return false;
    out = std::move(c);
    return true;
}

bool load_config(const std::string& path, Config& out, std::string& error) {
    std::string text;
    if (!read_file(path, text, error)) return false;
    const bool toml = path.size() >= 5 && path.compare(path.size() - 5, 5, ".toml") == 0;
    return toml ? parse_config_toml(text, path, out, error)
                : parse_config_ini(text, path, out, error);
}

bool load_config(const std::string& path, Params& out, GeneralConfig& general,
                 std::string& error) {
    Config c{out, general};
    if (!load_config(path, c, error)) return false;
    out = c.params;
    general = std::move(c.general);
    return true;
}

bool load_config(const std::string& path, Params& out, std::string& error) {
    GeneralConfig general;
    return load_config(path, out, general, error);
}

void save_config_toml(const Config& config, std::ostream& os) {
    os << "# RatSLAM configuration: every key (see docs/configuration.md).\n\n";
    write_sections(config, os, true);
}

void save_config_toml(const Params& params, std::ostream& os) {
    save_config_toml(Config{params, {}}, os);
}

void save_config_ini(const Config& config, std::ostream& os) {
    os << "# RatSLAM configuration: every key (see docs/configuration.md).\n\n";
    write_sections(config, os, false);
}

void write_config_reference(std::ostream& os) {
    const Config defaults;
    os << "| key | section | default | accepted values | meaning |\n";
    os << "|---|---|---|---|---|\n";
    for (const ConfigKey& key : config_keys()) {
        std::string def;
        if (key.type() == ValueType::Ignored) {
            def = "-";
        } else if (key.type() == ValueType::String) {
            def = format_value(key, defaults);
            def.insert(0, 1, '"');
            def += '"';
        } else {
            def = format_value(key, defaults);
        }
        os << "| `" << key.name << "` | " << key.section << " | " << def << " | "
           << describe_range(key) << " | " << key.meaning << (key.ours ? " (ours)" : "")
           << " |\n";
    }
}

}  // namespace ratslam::io
