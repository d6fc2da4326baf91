// Records what the robot sees and its odometry as a dataset directory in the
// replay format (docs/formats.md: frames/NNNNNN.pgm and odometry.csv, and
// compass.csv when every frame's motion has a compass heading), for replaying
// later or on another robot.
//
// Bounded: at most max_frames frames, their odometry rows held in memory
// reserved at open. Atomic as far as a directory can be: everything is
// written into a hidden sibling ".NAME.recording-PID" that finish() makes
// durable and renames into place, so DIR either does not exist or is a whole
// dataset. (After a crash the hidden sibling holds the frames so far.)
#pragma once

#include <cstddef>
#include <cstdio>
#include <string>
#include <vector>

#include "ratslam_drivers/source.hpp"

namespace ratslam::drivers {

enum class RecordResult { kOk, kFull, kError };

class DatasetRecorder {
public:
    DatasetRecorder() = default;
    ~DatasetRecorder();  // abandons an unfinished recording
    DatasetRecorder(const DatasetRecorder&) = delete;
    DatasetRecorder& operator=(const DatasetRecorder&) = delete;

    // `dir` must not exist yet; its parent must.
    bool open(const std::string& dir, int width, int height, std::size_t max_frames,
              std::string& error);
    // Writes the frame (its size must be the recording's) and keeps its
    // odometry row. kFull once max_frames are recorded; kError (see
    // last_error()) on a write failure or a time that does not increase.
    RecordResult add(const GreyFrame& frame, const Motion& motion);
    // Writes odometry.csv, syncs, and renames the directory into place.
    bool finish(std::string& error);
    // Removes the unfinished recording.
    void abandon();

    std::size_t frames() const { return rows_.size(); }
    const std::string& last_error() const { return error_; }

private:
    struct Row {
        double t, vtrans, vrot, compass;
    };
    bool write_frame(const GreyFrame& frame);
    // Writes tmp_/NAME: `header`, then one line per row from `line`.
    bool write_csv(const char* name, const char* header, int (*line)(FILE*, const Row&), std::string& error) const;

    std::string dir_, tmp_;
    int width_ = 0, height_ = 0;
    std::size_t max_frames_ = 0;
    std::vector<Row> rows_;
    std::string error_;
    bool open_ = false;
};

}  // namespace ratslam::drivers
