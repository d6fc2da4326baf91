// Dataset directories (docs/formats.md, "Dataset directory") and their atomic writing.
#pragma once

#include <string>
#include <vector>

#include "ratslam_sim/camera.hpp"
#include "ratslam_sim/robot.hpp"

namespace ratslam::sim {

struct Dataset {
    std::vector<Image> frames;    // one per sample
    std::vector<Sample> samples;  // odometry, ground truth, compass
    std::string config_ini;       // contents of config.ini ("" = no file)
    std::string source_md;        // contents of SOURCE.md ("" = no file)
    bool write_compass = true;    // write compass.csv
};

// Binary 8-bit PGM (P5).
std::string encode_pgm(const Image& image);

// The CSV texts, exactly as written.
std::string odometry_csv(const std::vector<Sample>& samples);
std::string groundtruth_csv(const std::vector<Sample>& samples);
std::string compass_csv(const std::vector<Sample>& samples);

// Writes a file and fsyncs it. On error sets `error` to "FILE: reason".
bool write_file_synced(const std::string& path, const std::string& contents,
                       std::string* error);

// Writes the dataset's files into the directory `dir`, which must not exist
// yet (it is created). Neither atomic nor synced by itself: commit_directory
// makes the files durable; see write_dataset.
bool write_dataset_files(const std::string& dir, const Dataset& data, std::string* error);

// Atomic replacement of directory `dir` by the already-written directory `tmp`
// (a sibling): makes everything under `tmp` durable (syncfs of its file system,
// or fsync of every file where syncfs fails, then fsync of every directory), renames `dir` aside if it exists, renames `tmp` into
// place, removes the old one. On error `dir` is left as it was.
bool commit_directory(const std::string& tmp, const std::string& dir, std::string* error);

// A fresh temporary sibling path for `dir` ("PARENT/.NAME.tmp-PID-N").
std::string temporary_sibling(const std::string& dir);

// Atomically writes a dataset directory: everything goes to a temporary
// sibling first, which is renamed into place at the end. On any error nothing
// is left behind, `error` names the file and false is returned.
bool write_dataset(const std::string& dir, const Dataset& data, std::string* error);

}  // namespace ratslam::sim
