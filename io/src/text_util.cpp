#include "text_util.hpp"

#include <charconv>
#include <cmath>
#include <system_error>

namespace ratslam::io::detail {

namespace {

bool is_space(char c) {
    return c == ' ' || c == '\t' || c == '\r' || c == '\n' || c == '\v' || c == '\f';
}

// from_chars does not accept a leading '+'.
std::string_view drop_plus(std::string_view s) {
    if (s.size() > 1 && s.front() == '+' && s[1] != '-' && s[1] != '+') s.remove_prefix(1);
    return s;
}

}  // namespace

std::string_view trim(std::string_view s) {
    while (!s.empty() && is_space(s.front())) s.remove_prefix(1);
    while (!s.empty() && is_space(s.back())) s.remove_suffix(1);
    return s;
}

std::string_view strip_inline_comment(std::string_view s) {
    s = trim(s);
    for (std::size_t i = 1; i < s.size(); ++i) {
        if ((s[i] == '#' || s[i] == ';') && is_space(s[i - 1])) return trim(s.substr(0, i));
    }
    if (!s.empty() && (s.front() == '#' || s.front() == ';')) return {};
    return s;
}

bool parse_integer(std::string_view s, long long& out) {
    s = drop_plus(s);
    if (s.empty()) return false;
    long long v = 0;
    const char* end = s.data() + s.size();
    const auto res = std::from_chars(s.data(), end, v, 10);
    if (res.ec != std::errc() || res.ptr != end) return false;
    out = v;
    return true;
}

bool parse_real(std::string_view s, double& out) {
    s = drop_plus(s);
    if (s.empty()) return false;
    double v = 0;
    const char* end = s.data() + s.size();
    const auto res = std::from_chars(s.data(), end, v, std::chars_format::general);
    if (res.ec != std::errc() || res.ptr != end || !std::isfinite(v)) return false;
    out = v;
    return true;
}

LineReader::LineReader(std::string_view text) : text_(text) {
    if (text_.substr(0, 3) == "\xEF\xBB\xBF") pos_ = 3;
}

bool LineReader::next(std::string_view& line) {
    if (pos_ >= text_.size()) return false;
    const std::size_t nl = text_.find('\n', pos_);
    const std::size_t end = nl == std::string_view::npos ? text_.size() : nl;
    line = text_.substr(pos_, end - pos_);
    if (!line.empty() && line.back() == '\r') line.remove_suffix(1);
    pos_ = nl == std::string_view::npos ? text_.size() : nl + 1;
    return true;
}

}  // namespace ratslam::io::detail
