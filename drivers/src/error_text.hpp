// Error texts written on the frame path without allocating: into a string
// whose capacity was reserved at set-up (longer texts are cut short).
#pragma once

#include <cstdarg>
#include <cstdio>
#include <cstring>
#include <string>

namespace ratslam::drivers::detail {

[[gnu::format(printf, 2, 3)]] inline void format_into(std::string& out, const char* format, ...) {
    out.resize(out.capacity());  // within capacity: no allocation
    va_list args;
    va_start(args, format);
    std::vsnprintf(out.data(), out.size() + 1, format, args);
    va_end(args);
    out.resize(std::strlen(out.c_str()));
}

}  // namespace ratslam::drivers::detail
