#include "ratslam_io/csv.hpp"

#include <cmath>
#include <cstdio>

#include "ratslam_io/files.hpp"
#include "text_util.hpp"

namespace ratslam::io {

namespace {

std::string at(const std::string& name, std::size_t line) {
    return name + ":" + std::to_string(line) + ": ";
}

std::string number_text(double v) {
    char buf[32];
    std::snprintf(buf, sizeof buf, "%.17g", v);
    return buf;
}

// Row i of a file read by parse_number_csv is on line i + 2.
bool check_increasing(const std::vector<double>& values, std::size_t columns,
                      const std::string& name, std::string& error) {
    for (std::size_t r = 1; r * columns < values.size(); ++r) {
        const double prev = values[(r - 1) * columns];
        const double t = values[r * columns];
        if (!(t > prev)) {
            error = at(name, r + 2) + "t " + number_text(t) +
                    " is not greater than the previous row's t " + number_text(prev) +
                    " (timestamps must be strictly increasing)";
            return false;
        }
    }
    return true;
}

}  // namespace

bool parse_number_csv(std::string_view text, const std::string& name, std::string_view header,
                      std::size_t columns, std::vector<double>& values, std::string& error) {
    values.clear();
    detail::LineReader lines(text);
    std::string_view line;
    if (!lines.next(line)) {
        error = name + ": empty file, expected the header '" + std::string(header) + "'";
        return false;
    }
    if (detail::trim(line) != header) {
        error = at(name, 1) + "expected the header '" + std::string(header) + "', got '" +
                std::string(detail::trim(line)) + "'";
        return false;
    }
    std::size_t line_no = 1;
    std::size_t blank_line = 0;  // first blank line seen (only allowed at the end)
    while (lines.next(line)) {
        ++line_no;
        const std::string_view content = detail::trim(line);
        if (content.empty()) {
            if (blank_line == 0) blank_line = line_no;
            continue;
        }
        if (blank_line != 0) {
            error = at(name, blank_line) + "empty line inside the data";
            values.clear();
            return false;
        }
        std::size_t fields = 0;
        bool ok = true;
        std::size_t start = 0;
        while (ok) {
            const std::size_t comma = content.find(',', start);
            const std::string_view field = detail::trim(
                content.substr(start, comma == std::string_view::npos ? std::string_view::npos
                                                                      : comma - start));
            double v = 0.0;
            if (++fields > columns || !detail::parse_real(field, v)) {
                ok = false;
            } else {
                values.push_back(v);
            }
            if (comma == std::string_view::npos) break;
            start = comma + 1;
        }
        if (!ok || fields != columns) {
            error = at(name, line_no) + "expected " + std::to_string(columns) + " numbers, got '" +
                    std::string(content) + "'";
            values.clear();
            return false;
        }
    }
    return true;
}

bool read_number_csv(const std::string& path, std::string_view header, std::size_t columns,
                     std::vector<double>& values, std::string& error) {
    std::string text;
    if (!read_file(path, text, error)) return false;
    return parse_number_csv(text, path, header, columns, values, error);
}

bool read_odometry_csv(const std::string& path, std::vector<OdometryRow>& rows,
                       std::string& error) {
    std::vector<double> v;
    if (!read_number_csv(path, "t,vtrans,vrot", 3, v, error)) return false;
    if (!check_increasing(v, 3, path, error)) return false;
    rows.resize(v.size() / 3);
    for (std::size_t i = 0; i < rows.size(); ++i) {
        rows[i] = OdometryRow{v[3 * i], v[3 * i + 1], v[3 * i + 2]};
    }
    return true;
}

bool read_groundtruth_csv(const std::string& path, std::vector<Pose>& rows, std::string& error) {
    std::vector<double> v;
    if (!read_number_csv(path, "t,x,y,th", 4, v, error)) return false;
    if (!check_increasing(v, 4, path, error)) return false;
    rows.resize(v.size() / 4);
    for (std::size_t i = 0; i < rows.size(); ++i) {
        rows[i] = Pose{v[4 * i], v[4 * i + 1], v[4 * i + 2], v[4 * i + 3]};
    }
    return true;
}

bool read_compass_csv(const std::string& path, std::vector<CompassRow>& rows, std::string& error) {
    std::vector<double> v;
    if (!read_number_csv(path, "t,heading", 2, v, error)) return false;
    if (!check_increasing(v, 2, path, error)) return false;
    rows.resize(v.size() / 2);
    for (std::size_t i = 0; i < rows.size(); ++i)
        rows[i] = CompassRow{v[2 * i], std::remainder(v[2 * i + 1], 2.0 * 3.141592653589793)};
    return true;
}

}  // namespace ratslam::io
