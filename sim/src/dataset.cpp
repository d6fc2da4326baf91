#include "ratslam_sim/dataset.hpp"

#include <fcntl.h>
#include <sys/stat.h>
#include <unistd.h>

#include <atomic>
#include <charconv>
#include <cerrno>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <system_error>

namespace fs = std::filesystem;

namespace ratslam::sim {

namespace {

std::string errno_text(int e) { return std::strerror(e); }

// Shortest text that reads back as exactly the same double.
void append_number(std::string& out, double v) {
    if (v == 0.0) v = 0.0;  // no "-0"
    char buf[64];
    const auto r = std::to_chars(buf, buf + sizeof buf, v);
    out.append(buf, r.ptr);
}

bool fsync_path(const std::string& path, bool directory, std::string* error) {
    const int fd = ::open(path.c_str(), (directory ? O_RDONLY | O_DIRECTORY : O_RDONLY) | O_CLOEXEC);
    if (fd < 0) {
        if (error) *error = path + ": cannot open for sync: " + errno_text(errno);
        return false;
    }
    const int rc = ::fsync(fd);
    const int e = errno;
    ::close(fd);
    if (rc != 0 && e != EINVAL) {  // some file systems cannot sync directories
        if (error) *error = path + ": fsync failed: " + errno_text(e);
        return false;
    }
    return true;
}

bool make_dir(const std::string& path, std::string* error) {
    if (::mkdir(path.c_str(), 0755) != 0) {
        if (error) *error = path + ": cannot create directory: " + errno_text(errno);
        return false;
    }
    return true;
}

std::string parent_of(const std::string& dir) {
    fs::path p = fs::path(dir).lexically_normal();
    if (!p.has_filename() && p.has_parent_path()) p = p.parent_path();
    fs::path parent = p.parent_path();
    return parent.empty() ? std::string(".") : parent.string();
}

std::string name_of(const std::string& dir) {
    fs::path p = fs::path(dir).lexically_normal();
    if (!p.has_filename() && p.has_parent_path()) p = p.parent_path();
    return p.filename().string();
}

std::atomic<unsigned> g_tmp_counter{0};

bool write_file(const std::string& path, const std::string& contents, bool sync, std::string* error) {
    const int fd = ::open(path.c_str(), O_WRONLY | O_CREAT | O_TRUNC | O_CLOEXEC, 0644);
    if (fd < 0) {
        if (error) *error = path + ": cannot create: " + errno_text(errno);
        return false;
    }
    std::size_t done = 0;
    while (done < contents.size()) {
        const ssize_t n = ::write(fd, contents.data() + done, contents.size() - done);
        if (n < 0) {
            if (errno == EINTR) continue;
            const int e = errno;
            ::close(fd);
            if (error) *error = path + ": write failed: " + errno_text(e);
            return false;
        }
        done += static_cast<std::size_t>(n);
    }
    if (sync && ::fsync(fd) != 0) {
        const int e = errno;
        ::close(fd);
        if (error) *error = path + ": fsync failed: " + errno_text(e);
        return false;
    }
    if (::close(fd) != 0) {
        if (error) *error = path + ": close failed: " + errno_text(errno);
        return false;
    }
    return true;
}

// Makes every file and directory under `root` durable. One syncfs() of the
// file system holding it is much cheaper than thousands of fsync() calls (one
// per frame); where syncfs is unavailable every file is fsynced. Directories
// are fsynced individually in both cases.
bool sync_tree(const std::string& root, std::string* error) {
    bool whole_fs = false;
    const int fd = ::open(root.c_str(), O_RDONLY | O_DIRECTORY | O_CLOEXEC);
    if (fd < 0) {
        if (error) *error = root + ": cannot open: " + errno_text(errno);
        return false;
    }
    whole_fs = ::syncfs(fd) == 0;
    ::close(fd);
    std::error_code ec;
    std::vector<std::string> dirs = {root};
    for (fs::recursive_directory_iterator it(root, ec), end; !ec && it != end; it.increment(ec)) {
        if (it->is_directory(ec)) {
            dirs.push_back(it->path().string());
        } else if (!whole_fs && !fsync_path(it->path().string(), false, error)) {
            return false;
        }
    }
    if (ec) {
        if (error) *error = root + ": cannot list: " + ec.message();
        return false;
    }
    for (const std::string& d : dirs)
        if (!fsync_path(d, true, error)) return false;
    return true;
}

}  // namespace

std::string encode_pgm(const Image& image) {
    std::string out = "P5\n" + std::to_string(image.width) + " " + std::to_string(image.height) + "\n255\n";
    out.append(reinterpret_cast<const char*>(image.pixels.data()), image.pixels.size());
    return out;
}

std::string odometry_csv(const std::vector<Sample>& samples) {
    std::string out = "t,vtrans,vrot\n";
    for (const Sample& s : samples) {
        append_number(out, s.t);
        out += ',';
        append_number(out, s.vtrans);
        out += ',';
        append_number(out, s.vrot);
        out += '\n';
    }
    return out;
}

std::string groundtruth_csv(const std::vector<Sample>& samples) {
    std::string out = "t,x,y,th\n";
    for (const Sample& s : samples) {
        append_number(out, s.t);
        out += ',';
        append_number(out, s.x);
        out += ',';
        append_number(out, s.y);
        out += ',';
        append_number(out, wrap_angle(s.th));
        out += '\n';
    }
    return out;
}

std::string compass_csv(const std::vector<Sample>& samples) {
    std::string out = "t,heading\n";
    for (const Sample& s : samples) {
        append_number(out, s.t);
        out += ',';
        append_number(out, s.compass);
        out += '\n';
    }
    return out;
}

bool write_file_synced(const std::string& path, const std::string& contents, std::string* error) {
    return write_file(path, contents, true, error);
}

bool write_dataset_files(const std::string& dir, const Dataset& data, std::string* error) {
    if (data.frames.size() != data.samples.size()) {
        if (error) *error = dir + ": internal error: frame and sample counts differ";
        return false;
    }
    if (!make_dir(dir, error)) return false;
    const std::string frames = dir + "/frames";
    if (!make_dir(frames, error)) return false;
    char name[32];
    for (std::size_t i = 0; i < data.frames.size(); ++i) {
        std::snprintf(name, sizeof name, "/%06zu.pgm", i);
        if (!write_file(frames + name, encode_pgm(data.frames[i]), false, error)) return false;
    }
    if (!write_file(dir + "/odometry.csv", odometry_csv(data.samples), false, error)) return false;
    if (!write_file(dir + "/groundtruth.csv", groundtruth_csv(data.samples), false, error)) return false;
    if (data.write_compass && !write_file(dir + "/compass.csv", compass_csv(data.samples), false, error))
        return false;
    if (!data.config_ini.empty() && !write_file(dir + "/config.ini", data.config_ini, false, error))
        return false;
    if (!data.source_md.empty() && !write_file(dir + "/SOURCE.md", data.source_md, false, error))
        return false;
    return true;
}

std::string temporary_sibling(const std::string& dir) {
    return parent_of(dir) + "/." + name_of(dir) + ".tmp-" + std::to_string(::getpid()) + "-" +
           std::to_string(g_tmp_counter.fetch_add(1));
}

bool commit_directory(const std::string& tmp, const std::string& dir, std::string* error) {
    if (!sync_tree(tmp, error)) return false;
    std::error_code ec;
    const bool existed = fs::exists(dir, ec);
    std::string old;
    if (existed) {
        old = temporary_sibling(dir) + ".old";
        if (::rename(dir.c_str(), old.c_str()) != 0) {
            if (error) *error = dir + ": cannot move the previous output aside: " + errno_text(errno);
            return false;
        }
    }
    if (::rename(tmp.c_str(), dir.c_str()) != 0) {
        const int e = errno;
        if (existed) (void)::rename(old.c_str(), dir.c_str());
        if (error) *error = dir + ": cannot rename " + tmp + " into place: " + errno_text(e);
        return false;
    }
    if (existed) fs::remove_all(old, ec);  // best effort: the new output is in place
    return fsync_path(parent_of(dir), true, error);
}

bool write_dataset(const std::string& dir, const Dataset& data, std::string* error) {
    std::error_code ec;
    fs::create_directories(parent_of(dir), ec);
    if (ec) {
        if (error) *error = parent_of(dir) + ": cannot create directory: " + ec.message();
        return false;
    }
    const std::string tmp = temporary_sibling(dir);
    std::string err;
    if (!write_dataset_files(tmp, data, &err) || !commit_directory(tmp, dir, &err)) {
        fs::remove_all(tmp, ec);
        if (err.compare(0, tmp.size(), tmp) == 0) err = dir + err.substr(tmp.size());
        if (error) *error = err;
        return false;
    }
    return true;
}

}  // namespace ratslam::sim
