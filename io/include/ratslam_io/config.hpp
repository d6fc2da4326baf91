// Configuration files -> ratslam::Params.
//
// Two formats are read:
//  - the project's TOML format (path ending in ".toml"): tables [general],
//    [ratslam], [visual_odometry] (and [draw], accepted and ignored);
//  - OpenRatSLAM's INI config files as they are (any other extension):
//    "key=value" lines in sections [general], [ratslam], [visual_odometry] and
//    [draw] (graphics only; OpenRatSLAM's draw keys are accepted and ignored).
//
// Every key, its section, its field, its type and its valid range live in one
// table (config_keys()) used by both parsers, by the writer and by the
// reference printer (docs/configuration.md).
#pragma once

#include <cstdint>
#include <iosfwd>
#include <span>
#include <string>
#include <string_view>
#include <variant>

#include "ratslam/params.hpp"

namespace ratslam::io {

// The [general] section: not engine parameters, but needed by front ends.
struct GeneralConfig {
    // ROS topic prefix of OpenRatSLAM (e.g. "irat_red", "/newcollege/").
    std::string topic_root;
};

// What one configuration file yields.
struct Config {
    Params params;
    GeneralConfig general;
};

enum class ValueType { Integer, Unsigned32, Real, String, Ignored };

// Accessors from the whole configuration to one field.
using IntField = int& (*)(Config&);
using U32Field = std::uint32_t& (*)(Config&);
using RealField = double& (*)(Config&);
using StringField = std::string& (*)(Config&);
// monostate = accepted and ignored (OpenRatSLAM's [draw] keys).
using FieldRef = std::variant<std::monostate, IntField, U32Field, RealField, StringField>;

// One configuration key. Numeric values must lie in [min, max] (or (min, max]
// when min_exclusive); allow_minus_one additionally admits -1 ("full size").
struct ConfigKey {
    std::string_view name;
    std::string_view section;  // "general", "ratslam", "visual_odometry", "draw"
    FieldRef field;
    double min;
    double max;
    bool min_exclusive;
    bool allow_minus_one;
    bool ours;  // not an OpenRatSLAM key
    std::string_view meaning;

    ValueType type() const;
};

// The table of every key, in file order.
std::span<const ConfigKey> config_keys();
// nullptr if there is no such key (in any section).
const ConfigKey* find_config_key(std::string_view name);

// Human-readable description of the accepted values, e.g. "an integer >= 3".
std::string describe_range(const ConfigKey& key);
// The key's value in c, formatted as in a config file ("" for ignored keys).
std::string format_value(const ConfigKey& key, const Config& c);

// Loads a configuration file. The format is chosen by the extension (".toml"
// = TOML, anything else = OpenRatSLAM INI). Keys that are not given keep the
// values that `out` already holds (start from a default-constructed Params to
// get the defaults). On failure returns false, leaves `out` unchanged and sets
// `error` to "FILE:LINE: key 'KEY': problem" (or "FILE: problem").
bool load_config(const std::string& path, Params& out, std::string& error);
bool load_config(const std::string& path, Params& out, GeneralConfig& general,
                 std::string& error);
bool load_config(const std::string& path, Config& out, std::string& error);

// The same from text; `name` is used in error messages.
bool parse_config_ini(std::string_view text, const std::string& name, Config& out,
                      std::string& error);
bool parse_config_toml(std::string_view text, const std::string& name, Config& out,
                       std::string& error);

// One "KEY=VALUE" given on a command line (`--set`), applied over `out` with
// the key's own type and range (the section is the key's). On failure returns
// false, leaves `out` unchanged and sets `error` to "--set 'TEXT': problem".
// Whether the parameters agree with each other is validate()'s business, as
// for a file.
bool apply_config_setting(std::string_view setting, Config& out, std::string& error);

// Writes every key (all sections but [draw]) in the TOML format, so that a run
// can record its effective configuration. Reading the output back yields
// exactly the same values.
void save_config_toml(const Params& params, std::ostream& os);
void save_config_toml(const Config& config, std::ostream& os);
// The same in OpenRatSLAM's INI format.
void save_config_ini(const Config& config, std::ostream& os);

// The configuration reference as a markdown table: key, section, default,
// accepted values, meaning.
void write_config_reference(std::ostream& os);

}  // namespace ratslam::io
