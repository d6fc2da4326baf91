#include "ratslam_drivers/recorder.hpp"

#include <fcntl.h>
#include <sys/stat.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <filesystem>

#include "error_text.hpp"

namespace ratslam::drivers {

namespace {

bool write_all(int fd, const void* data, std::size_t size) {
    const auto* p = static_cast<const char*>(data);
    while (size > 0) {
        const ssize_t n = ::write(fd, p, size);
        if (n < 0 && errno == EINTR) continue;
        if (n <= 0) return false;
        p += n;
        size -= static_cast<std::size_t>(n);
    }
    return true;
}

bool fsync_path(const std::string& path, int flags) {
    const int fd = ::open(path.c_str(), flags | O_CLOEXEC);
    if (fd < 0) return false;
    const bool ok = ::fsync(fd) == 0;
    ::close(fd);
    return ok;
}

std::string parent_of(const std::string& dir) {
    const std::filesystem::path p = std::filesystem::path(dir).parent_path();
    return p.empty() ? "." : p.string();
}

}  // namespace

DatasetRecorder::~DatasetRecorder() { abandon(); }

bool DatasetRecorder::open(const std::string& dir, int width, int height, std::size_t max_frames,
                           std::string& error) {
    abandon();
    std::error_code ec;
    if (std::filesystem::exists(dir, ec)) {
        error = dir + ": already exists (a recording never replaces anything)";
        return false;
    }
    if (width <= 0 || height <= 0 || max_frames == 0) {
        error = dir + ": a recording needs a positive frame size and max_frames";
        return false;
    }
    std::string hidden = ".";
    hidden += std::filesystem::path(dir).filename().string();
    hidden += ".recording-";
    hidden += std::to_string(::getpid());
    tmp_ = (std::filesystem::path(parent_of(dir)) / hidden).string();
    std::filesystem::remove_all(tmp_, ec);  // a leftover of an earlier run of this process id
    if (::mkdir(tmp_.c_str(), 0777) != 0 || ::mkdir((tmp_ + "/frames").c_str(), 0777) != 0) {
        error = tmp_ + ": cannot create the recording directory: " + std::strerror(errno);
        std::filesystem::remove_all(tmp_, ec);
        return false;
    }
    dir_ = dir;
    width_ = width;
    height_ = height;
    max_frames_ = max_frames;
    rows_.clear();
    rows_.reserve(max_frames);
    error_.reserve(tmp_.size() + 256);
    open_ = true;
    return true;
}

bool DatasetRecorder::write_frame(const GreyFrame& frame) {
    // Fixed buffers: no allocation per frame.
    char path[4096];
    std::snprintf(path, sizeof path, "%s/frames/%06zu.pgm", tmp_.c_str(), rows_.size());
    char header[64];
    const int header_size = std::snprintf(header, sizeof header, "P5\n%d %d\n255\n", width_, height_);
    const int fd = ::open(path, O_WRONLY | O_CREAT | O_EXCL | O_CLOEXEC, 0666);
    if (fd < 0) {
        detail::format_into(error_, "%s: %s", path, std::strerror(errno));
        return false;
    }
    const bool ok = write_all(fd, header, static_cast<std::size_t>(header_size)) &&
                    write_all(fd, frame.pixels.data(), frame.pixels.size());
    const int e = errno;
    if (::close(fd) != 0 || !ok) {
        detail::format_into(error_, "%s: writing: %s", path, std::strerror(ok ? errno : e));
        return false;
    }
    return true;
}

RecordResult DatasetRecorder::add(const GreyFrame& frame, const Motion& motion) {
    if (!open_) return RecordResult::kError;
    if (rows_.size() >= max_frames_) return RecordResult::kFull;
    if (frame.width != width_ || frame.height != height_ ||
        frame.pixels.size() != static_cast<std::size_t>(width_) * static_cast<std::size_t>(height_)) {
        detail::format_into(error_, "%s: frame %zu is %dx%d, the recording %dx%d", dir_.c_str(),
                            rows_.size(), frame.width, frame.height, width_, height_);
        return RecordResult::kError;
    }
    // odometry.csv needs strictly increasing times.
    if (!rows_.empty() && !(frame.t > rows_.back().t)) {
        detail::format_into(error_, "%s: frame %zu at t = %.17g does not come after %.17g",
                            dir_.c_str(), rows_.size(), frame.t, rows_.back().t);
        return RecordResult::kError;
    }
    if (!write_frame(frame)) return RecordResult::kError;
    rows_.push_back({frame.t, motion.vtrans, motion.vrot, motion.compass});  // within the reserved capacity
    return RecordResult::kOk;
}

bool DatasetRecorder::write_csv(const char* name, const char* header, int (*line)(FILE*, const Row&),
                                std::string& error) const {
    const std::string csv = tmp_ + "/" + name;
    FILE* f = std::fopen(csv.c_str(), "wx");
    bool ok = f != nullptr;
    if (ok) {
        ok = std::fputs(header, f) >= 0;
        for (const Row& r : rows_) ok = ok && line(f, r) > 0;
        ok = (std::fflush(f) == 0) && ok && ::fsync(fileno(f)) == 0;
        ok = (std::fclose(f) == 0) && ok;
    }
    if (!ok) error = csv + ": " + std::strerror(errno);
    return ok;
}

bool DatasetRecorder::finish(std::string& error) {
    if (!open_) {
        error = "no recording is open";
        return false;
    }
    if (!write_csv("odometry.csv", "t,vtrans,vrot\n",
                   [](FILE* f, const Row& r) { return std::fprintf(f, "%.17g,%.17g,%.17g\n", r.t, r.vtrans, r.vrot); },
                   error))
        return false;
    // A heading on every frame or no compass.csv (a file of N rows or none).
    const bool compass = !rows_.empty() &&
                         std::none_of(rows_.begin(), rows_.end(), [](const Row& r) { return std::isnan(r.compass); });
    if (compass && !write_csv("compass.csv", "t,heading\n",
                              [](FILE* f, const Row& r) { return std::fprintf(f, "%.17g,%.17g\n", r.t, r.compass); },
                              error))
        return false;
    // The frames were written without fsync; syncfs makes all of them durable
    // at once, then the directories, then the rename, then the parent.
    const int dfd = ::open(tmp_.c_str(), O_RDONLY | O_DIRECTORY | O_CLOEXEC);
    const bool synced = dfd >= 0 && ::syncfs(dfd) == 0;
    if (dfd >= 0) ::close(dfd);
    if (!synced || !fsync_path(tmp_ + "/frames", O_RDONLY | O_DIRECTORY) ||
        !fsync_path(tmp_, O_RDONLY | O_DIRECTORY)) {
        error = tmp_ + ": cannot sync the recording: " + std::strerror(errno);
        return false;
    }
    std::error_code ec;
    if (std::filesystem::exists(dir_, ec)) {
        error = dir_ + ": appeared while recording; the recording stays in " + tmp_;
        return false;
    }
    if (::rename(tmp_.c_str(), dir_.c_str()) != 0) {
        error = dir_ + ": cannot move the recording into place: " + std::strerror(errno);
        return false;
    }
    fsync_path(parent_of(dir_), O_RDONLY | O_DIRECTORY);
    open_ = false;
    tmp_.clear();
    return true;
}

void DatasetRecorder::abandon() {
    if (!open_) return;
    std::error_code ec;
    std::filesystem::remove_all(tmp_, ec);
    open_ = false;
    tmp_.clear();
    rows_.clear();
}

}  // namespace ratslam::drivers
