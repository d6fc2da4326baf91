// Helpers for the integration tests of the `ratslam` executable: running it as a
// subprocess, fresh temporary directories, and building datasets on disk.
#pragma once

#include <cstddef>
#include <filesystem>
#include <string>
#include <utility>
#include <vector>

#include <nlohmann/json.hpp>

namespace ratslam::tools_test {

namespace fs = std::filesystem;

// What one run of the executable left behind.
struct RunResult {
    int code = -1;    // exit status; 128 + signal number if it was killed
    std::string out;  // everything it wrote to stdout
    std::string err;  // everything it wrote to stderr
};

// Runs `ratslam ARGS...` (the executable under test, RATSLAM_EXE) with stdout and
// stderr captured into files of `capture_dir` (created if needed; pass a
// directory outside the one a test inspects for stray files).
RunResult run_ratslam(const std::vector<std::string>& args, const fs::path& capture_dir);

// A fresh, empty temporary directory, removed with everything in it on
// destruction (kept if RATSLAM_KEEP_TEST_DIRS is set in the environment).
class TempDir {
public:
    TempDir();
    ~TempDir();
    TempDir(const TempDir&) = delete;
    TempDir& operator=(const TempDir&) = delete;
    const fs::path& path() const { return path_; }
    fs::path operator/(const std::string& name) const { return path_ / name; }

private:
    fs::path path_;
};

std::string read_text(const fs::path& file);  // "" if it cannot be read
void write_text(const fs::path& file, const std::string& text);
std::vector<std::string> read_lines(const fs::path& file);  // without the '\n'

// A CSV file's rows after its header, split at commas.
struct Row {
    std::vector<std::string> cells;
    double num(std::size_t i) const { return std::stod(cells[i]); }
};
std::vector<Row> csv_rows(const fs::path& file);
nlohmann::json read_json(const fs::path& file);              // null if unreadable

// `ratslam eval ARGS... --json WORK/NAME.json` (ARGS: a map directory and its
// --truth options); returns the map over its experiences (experience_map).
nlohmann::json experience_eval(const fs::path& work, const std::vector<std::string>& args, const std::string& name);
// Its RMSE after one alignment, and robot `robot`'s part aligned on its own
// (-1 when the map holds none of that robot's experiences).
double map_rmse(const nlohmann::json& experience_map);
double part_rmse(const nlohmann::json& experience_map, int robot);
// `ratslam eval RESULT --truth DATASET --json WORK/NAME.json`: the map
// trajectory's ATE RMSE after SE(2) alignment.
double trajectory_ate(const fs::path& work, const fs::path& result, const fs::path& dataset, const std::string& name);

// Every path below `dir` (relative, sorted), to check that a failed run created nothing.
std::vector<std::string> list_tree(const fs::path& dir);

// `ratslam sim loop --out OUT --seed SEED`; returns OUT/A (empty path on failure,
// with a gtest failure recorded).
fs::path simulate_loop(const fs::path& out, int seed = 1);

// Ground-truth position (x, y) in a dataset's groundtruth.csv nearest to time t.
std::pair<double, double> truth_position(const fs::path& dataset, double t);

// Number of frames of a dataset directory (rows of odometry.csv).
std::size_t dataset_frames(const fs::path& dataset);

// Copies frames [first, first + count) of a dataset directory into `dst`,
// renumbered from 0 with their original timestamps, with the matching rows of
// odometry.csv, groundtruth.csv and compass.csv (if present) and a copy of
// config.ini (if present).
void copy_dataset_range(const fs::path& src, const fs::path& dst, std::size_t first, std::size_t count);

// Appends `frames` frames to a dataset directory in which the robot stands
// still where its last frame was: that frame's image again, `dt` s apart, no
// motion, its ground truth and compass unchanged (as present).
void append_standing(const fs::path& dataset, std::size_t frames, double dt);

// Writes a small synthetic dataset (64x48 PGM frames with a texture that changes
// from frame to frame, odometry, ground truth and a config.ini suited to it).
void write_tiny_dataset(const fs::path& dst, std::size_t frames);

// An 8-bit grey binary PGM (P5).
void write_pgm(const fs::path& file, int width, int height, const std::vector<unsigned char>& pixels);

}  // namespace ratslam::tools_test
