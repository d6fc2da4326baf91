// CSV files of numbers (docs/formats.md): a fixed header line, then one row of
// comma-separated finite numbers a line. Errors name the file and the line.
#pragma once

#include <cstddef>
#include <string>
#include <string_view>
#include <vector>

namespace ratslam::io {

// One row of odometry.csv: the frame's time (s) and the mean speeds since the
// previous frame (m/s, rad/s counter-clockwise).
struct OdometryRow {
    double t = 0.0;
    double vtrans = 0.0;
    double vrot = 0.0;
};

// One row of groundtruth.csv: time (s), position (m) and heading (rad).
struct Pose {
    double t = 0.0;
    double x = 0.0;
    double y = 0.0;
    double th = 0.0;
};

// Reads a CSV file whose first line is exactly `header` (trailing white space
// and CRLF allowed) followed by rows of `columns` finite numbers. `values`
// receives them row after row (rows = values.size() / columns); row i is on
// line i + 2. Blank lines are allowed only at the end of the file. Errors:
// "PATH:LINE: expected 3 numbers, got '...'", "PATH:1: expected header
// 't,vtrans,vrot', got '...'".
bool read_number_csv(const std::string& path, std::string_view header, std::size_t columns,
                     std::vector<double>& values, std::string& error);
// The same on text already read; `name` is used in messages.
bool parse_number_csv(std::string_view text, const std::string& name, std::string_view header,
                      std::size_t columns, std::vector<double>& values, std::string& error);

// odometry.csv ("t,vtrans,vrot"); t must be strictly increasing.
bool read_odometry_csv(const std::string& path, std::vector<OdometryRow>& rows,
                       std::string& error);
// groundtruth.csv ("t,x,y,th"); t must be strictly increasing.
bool read_groundtruth_csv(const std::string& path, std::vector<Pose>& rows, std::string& error);

// One row of compass.csv: time (s) and the compass heading (rad,
// counter-clockwise, in the world's frame).
struct CompassRow {
    double t = 0.0;
    double heading = 0.0;
};
// compass.csv ("t,heading"); t must be strictly increasing, headings are
// wrapped into [-pi, pi].
bool read_compass_csv(const std::string& path, std::vector<CompassRow>& rows, std::string& error);

}  // namespace ratslam::io
