// Parsing of the command lines' numeric option values, shared by the sub-commands.
#pragma once

#include <cstdlib>

namespace ratslam::tools {

// A whole decimal number in [lo, hi], nothing after it.
inline bool parse_int(const char* v, int lo, int hi, int& out) {
    char* end = nullptr;
    const long k = std::strtol(v, &end, 10);
    if (end == v || *end != '\0' || k < lo || k > hi) return false;
    out = static_cast<int>(k);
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

}  // namespace ratslam::tools
