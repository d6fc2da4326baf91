// Writing a frame source as a dataset directory (docs/formats.md).
#include <cstdio>
#include <filesystem>
#include <fstream>

#include "ratslam_io/files.hpp"
#include "ratslam_io/frame_source.hpp"

namespace ratslam::io {

namespace fs = std::filesystem;

namespace {

bool write_pgm(const fs::path& file, const Frame& f, std::string& error) {
    std::ofstream out(file, std::ios::binary);
    out << "P5\n" << f.width << " " << f.height << "\n255\n";
    out.write(reinterpret_cast<const char*>(f.pixels.data()), static_cast<std::streamsize>(f.pixels.size()));
    out.close();
    if (!out) error = file.string() + ": write failed";
    return static_cast<bool>(out);
}

std::string odometry_row(const Frame& f) {
    char buf[96];
    std::snprintf(buf, sizeof buf, "%.17g,%.17g,%.17g\n", f.t, f.vtrans, f.vrot);
    return buf;
}

// Writes the frames and odometry.csv into `tmp`.
bool write_contents(FrameSource& source, const fs::path& tmp, std::string& error) {
    if (!make_directories((tmp / "frames").string(), error)) return false;
    std::string odometry = "t,vtrans,vrot\n";
    Frame f;
    while (source.next(f, error)) {
        char name[32];
        std::snprintf(name, sizeof name, "%06zu.pgm", f.index);
        if (!write_pgm(tmp / "frames" / name, f, error)) return false;
        odometry += odometry_row(f);
    }
    if (!error.empty()) return false;
    return write_file_atomic((tmp / "odometry.csv").string(), odometry, error);
}

}  // namespace

bool write_dataset_directory(FrameSource& source, const std::string& dir, std::string& error) {
    std::error_code ec;
    if (fs::exists(dir, ec) && !(fs::is_directory(dir, ec) && fs::is_empty(dir, ec))) {
        error = dir + ": exists and is not an empty directory (not overwritten)";
        return false;
    }
    const std::string tmp = temp_path_beside(dir);
    if (!write_contents(source, tmp, error)) {
        fs::remove_all(tmp, ec);
        return false;
    }
    // An empty directory in the way is replaced by the finished one.
    if (fs::is_directory(dir, ec)) fs::remove(dir, ec);
    return commit_temp(tmp, dir, error);
}

#ifndef RATSLAM_HAVE_ROSBAG
bool write_rosbag(FrameSource&, const std::string& path, const BagWriteTopics&, double, std::string& error) {
    error = path + ": this build has no ROS bag support, so it cannot write bags (install the packages of "
                   "scripts/install-deps.sh and configure with -DRATSLAM_WITH_ROSBAG=ON)";
    return false;
}
#endif

}  // namespace ratslam::io
