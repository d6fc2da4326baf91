// Parsing of the command lines' numeric option values, shared by the sub-commands.
#pragma once

#include <cerrno>
#include <cstdio>
#include <cstdlib>
#include <string>

#include "ratslam/merge_evidence.hpp"

namespace ratslam::tools {

// A whole decimal number in [lo, hi], nothing after it.
inline bool parse_int(const char* v, int lo, int hi, int& out) {
    char* end = nullptr;
    const long k = std::strtol(v, &end, 10);
    if (end == v || *end != '\0' || k < lo || k > hi) return false;
    out = static_cast<int>(k);
    return true;
}

// `--NAME N` of `ratslam COMMAND`: a whole number in [lo, hi] into `out`; on
// a bad value prints "ratslam COMMAND: --NAME expects LO..HI, got 'V'" and
// returns false.
inline bool parse_int_option(const char* command, const char* name, const char* v, int lo, int hi, int& out) {
    if (parse_int(v, lo, hi, out)) return true;
    std::fprintf(stderr, "ratslam %s: %s expects %d..%d, got '%s'\n", command, name, lo, hi, v);
    return false;
}

// An argument of `ratslam COMMAND` that is no known option: an option it does
// not know (said, with the usage) or its one DATASET (a second one is said).
// False when the command line is bad.
inline bool take_dataset_argument(const char* command, const std::string& a, std::string& dataset,
                                  void (*usage)(std::FILE*)) {
    if (!a.empty() && a[0] == '-') {
        std::fprintf(stderr, "ratslam %s: unknown option '%s'\n", command, a.c_str());
        usage(stderr);
        return false;
    }
    if (!dataset.empty()) {
        std::fprintf(stderr, "ratslam %s: more than one dataset given ('%s')\n", command, a.c_str());
        return false;
    }
    dataset = a;
    return true;
}

// A decimal number in [lo, hi] (not NaN), nothing after it.
inline bool parse_real(const char* v, double lo, double hi, double& out) {
    char* end = nullptr;
    const double x = std::strtod(v, &end);
    if (end == v || *end != '\0' || !(x >= lo) || !(x <= hi)) return false;
    out = x;
    return true;
}

// A whole non-negative decimal number: digits only (strtoull alone would take
// "-1" as 2^64 - 1, and " 5" or "+5"), within unsigned long long.
inline bool parse_count(const std::string& v, unsigned long long& out) {
    if (v.empty() || v.find_first_not_of("0123456789") != std::string::npos) return false;
    errno = 0;
    out = std::strtoull(v.c_str(), nullptr, 10);
    return errno == 0;
}

// --compass-deg D (0..180) into evidence.compass_tolerance (radians); on a
// bad value prints "ratslam COMMAND: --compass-deg expects ..." and returns false.
inline bool parse_compass_deg(const char* command, const char* v, MergeEvidenceParams& evidence) {
    double deg = 0.0;
    if (!parse_real(v, 0.0, 180.0, deg)) {
        std::fprintf(stderr, "ratslam %s: --compass-deg expects degrees in 0..180, got '%s'\n", command, v);
        return false;
    }
    evidence.compass_tolerance = compass_tolerance_from_deg(deg);
    return true;
}

// --odometry wheel|visual into `visual`; on a bad value prints "ratslam
// COMMAND: --odometry expects ..." and returns false.
inline bool parse_odometry(const char* command, const char* v, bool& visual) {
    const std::string s = v;
    if (s != "wheel" && s != "visual") {
        std::fprintf(stderr, "ratslam %s: --odometry expects 'wheel' or 'visual', got '%s'\n", command, v);
        return false;
    }
    visual = s == "visual";
    return true;
}

}  // namespace ratslam::tools
