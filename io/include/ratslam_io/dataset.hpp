// Reading datasets (docs/formats.md): a dataset directory (frames/NNNNNN.pgm
// or .png, odometry.csv, optional groundtruth.csv and compass.csv) or a video file with its
// odometry in a CSV file beside it.
#pragma once

#include <cstddef>
#include <cstdint>
#include <limits>
#include <memory>
#include <string>
#include <vector>

#include "ratslam_io/csv.hpp"

namespace ratslam::io {

// One camera frame with its odometry row.
struct Frame {
    std::size_t index = 0;  // 0-based frame number
    double t = 0.0;         // timestamp (s)
    double vtrans = 0.0;    // mean translation speed since the previous frame (m/s)
    double vrot = 0.0;      // mean rotation speed since the previous frame (rad/s, CCW)
    // The motion since the previous frame is not known (odometry_gaps.csv: a
    // joint between recordings, a robot carried); vtrans and vrot say nothing.
    bool odometry_gap = false;
    // The compass heading at this frame (compass.csv: rad, counter-clockwise,
    // in the world's frame), NaN without one.
    double compass = std::numeric_limits<double>::quiet_NaN();
    int width = 0;
    int height = 0;
    // 8-bit grey, row-major, width * height bytes. Reused between calls: once
    // sized, next() does not reallocate it.
    std::vector<std::uint8_t> pixels;
};

class DatasetReader {
public:
    DatasetReader();
    ~DatasetReader();
    DatasetReader(DatasetReader&&) noexcept;
    DatasetReader& operator=(DatasetReader&&) noexcept;
    DatasetReader(const DatasetReader&) = delete;
    DatasetReader& operator=(const DatasetReader&) = delete;

    // Opens and validates a dataset, up front:
    //  - a directory: frames/ holds frames 0..N-1 (six-digit names, .pgm or
    //    .png) without gaps, odometry.csv has N rows with strictly increasing
    //    t, groundtruth.csv and compass.csv (if present) have N rows with the
    //    same t;
    //  - a video file (e.g. route.avi): odometry from route.csv beside it,
    //    else odometry.csv in the same directory (then also groundtruth.csv
    //    and compass.csv there, if present); the video's frame count must match the rows.
    // A directory's optional odometry_gaps.csv lists frames (column `frame`,
    // strictly increasing, 1..N-1) whose motion since the previous frame is
    // not known.
    // The first frame is decoded to learn the image size. On failure returns
    // false with `error` naming the file and the problem.
    bool open(const std::string& path, std::string& error);

    // Reads the next frame into `out` (converted to 8-bit grey). Returns false
    // at the end (with `error` empty) or on an error (with `error` set: an
    // unreadable or corrupt image, a frame of another size than the first, a
    // video that ends early or has more frames than odometry rows).
    bool next(Frame& out, std::string& error);

    // Goes back to the first frame.
    bool rewind(std::string& error);

    bool is_open() const;
    bool is_video() const;
    std::size_t size() const;      // number of frames
    std::size_t position() const;  // index of the frame next() returns next
    int width() const;             // of every frame (the first one's size)
    int height() const;
    const std::string& path() const;
    const std::string& odometry_path() const;
    const std::vector<OdometryRow>& odometry() const;
    bool has_groundtruth() const;
    const std::vector<Pose>& groundtruth() const;  // empty if there is none
    const std::vector<std::size_t>& odometry_gaps() const;  // frame numbers, increasing
    // Path of frame i's image file (directory datasets; "" for a video).
    std::string frame_path(std::size_t i) const;

private:
    struct Impl;
    std::unique_ptr<Impl> impl_;
};

// Reads an odometry_gaps.csv of a dataset with `frames` frames.
bool read_odometry_gaps_csv(const std::string& path, std::size_t frames, std::vector<std::size_t>& gaps,
                            std::string& error);

// Reads DIR/groundtruth.csv (or the file itself if `path` is a file).
bool read_groundtruth(const std::string& path, std::vector<Pose>& out, std::string& error);

}  // namespace ratslam::io
