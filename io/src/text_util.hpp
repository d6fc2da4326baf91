// Small text helpers shared by the parsers (not part of the public API).
#pragma once

#include <cstddef>
#include <string_view>

namespace ratslam::io::detail {

// Removes spaces, tabs, CR and LF (and other ASCII white space) at both ends.
std::string_view trim(std::string_view s);

// Trims, then drops a trailing "# ..." or "; ..." comment that is preceded by
// white space (so "a#b" keeps its '#').
std::string_view strip_inline_comment(std::string_view s);

// Whole-string integer: optional sign, decimal digits, nothing else.
bool parse_integer(std::string_view s, long long& out);
// Whole-string finite decimal number (optional sign, fraction, exponent).
bool parse_real(std::string_view s, double& out);

// Splits text into lines (LF or CRLF; a final line without LF counts; a
// UTF-8 byte-order mark at the start is skipped). The views exclude the
// line terminator.
class LineReader {
public:
    explicit LineReader(std::string_view text);
    bool next(std::string_view& line);

private:
    std::string_view text_;
    std::size_t pos_ = 0;
};

}  // namespace ratslam::io::detail
