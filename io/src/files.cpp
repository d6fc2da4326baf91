#include "ratslam_io/files.hpp"

#include <fcntl.h>
#include <sys/stat.h>
#include <unistd.h>

#include <atomic>
#include <cerrno>
#include <chrono>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <system_error>
#include <vector>

namespace ratslam::io {

namespace {

std::string errno_text(int err) { return std::strerror(err); }

// Closes a descriptor at scope exit unless released.
class Fd {
public:
    explicit Fd(int fd) : fd_(fd) {}
    Fd(const Fd&) = delete;
    Fd& operator=(const Fd&) = delete;
    ~Fd() {
        if (fd_ >= 0) ::close(fd_);
    }
    int get() const { return fd_; }
    // Closes now and reports the result.
    int close() {
        const int r = ::close(fd_);
        fd_ = -1;
        return r;
    }

private:
    int fd_;
};

bool write_all(int fd, std::string_view data) {
    const char* p = data.data();
    std::size_t left = data.size();
    while (left > 0) {
        const ssize_t n = ::write(fd, p, left);
        if (n < 0) {
            if (errno == EINTR) continue;
            return false;
        }
        if (n == 0) {  // no progress: give up rather than spin
            errno = EIO;
            return false;
        }
        p += n;
        left -= static_cast<std::size_t>(n);
    }
    return true;
}

int fsync_retry(int fd) {
    int r = 0;
    do {
        r = ::fsync(fd);
    } while (r != 0 && errno == EINTR);
    return r;
}

// Creates a new, uniquely named file next to the target, with mode 0666 less
// the umask (as any newly created file), and returns its descriptor (or -1).
int create_temp_file(const std::string& base, std::string& tmp_path) {
    static std::atomic<unsigned long> counter{0};
    for (int attempt = 0; attempt < 100; ++attempt) {
        const auto now = std::chrono::steady_clock::now().time_since_epoch().count();
        tmp_path = base + std::to_string(::getpid()) + "." + std::to_string(counter++) + "." +
                   std::to_string(static_cast<unsigned long long>(now) % 1000000007ULL);
        const int fd = ::open(tmp_path.c_str(), O_WRONLY | O_CREAT | O_EXCL | O_CLOEXEC, 0666);
        if (fd >= 0 || errno != EEXIST) return fd;
    }
    return -1;
}

bool fsync_path(const std::string& path, bool directory) {
    Fd fd(::open(path.c_str(), (directory ? O_RDONLY | O_DIRECTORY : O_RDONLY) | O_CLOEXEC));
    if (fd.get() < 0) return false;
    // Some file systems cannot sync a directory (EINVAL): nothing to do there.
    return fsync_retry(fd.get()) == 0 || (directory && errno == EINVAL);
}

}  // namespace

std::string temp_path_beside(const std::string& path) {
    static std::atomic<unsigned long> counter{0};
    const std::filesystem::path target(path);
    const std::filesystem::path dir = target.has_parent_path() ? target.parent_path() : std::filesystem::path(".");
    // Built by appending: GCC 12 warns falsely (-Wrestrict) on "." + std::string.
    std::string name(1, '.');
    name += target.filename().string();
    name += ".tmp.";
    name += std::to_string(::getpid());
    name += '.';
    name += std::to_string(counter++);
    return (dir / name).string();
}

bool commit_temp(const std::string& tmp, const std::string& path, std::string& error) {
    namespace fs = std::filesystem;
    std::error_code ec;
    const bool directory = fs::is_directory(tmp, ec);
    auto fail = [&](const std::string& what) {
        error = path + ": " + what;
        fs::remove_all(tmp, ec);
        return false;
    };
    if (directory) {
        for (const fs::directory_entry& e : fs::recursive_directory_iterator(tmp, ec)) {
            const bool is_dir = e.is_directory();
            if ((is_dir || e.is_regular_file()) && !fsync_path(e.path().string(), is_dir))
                return fail("fsync of " + e.path().string() + " failed: " + errno_text(errno));
        }
        if (ec) return fail("cannot list " + tmp + ": " + ec.message());
    }
    if (!fsync_path(tmp, directory)) return fail("fsync failed: " + errno_text(errno));
    if (::rename(tmp.c_str(), path.c_str()) != 0) return fail("rename failed: " + errno_text(errno));
    const fs::path parent = fs::path(path).has_parent_path() ? fs::path(path).parent_path() : fs::path(".");
    if (!fsync_path(parent.string(), true)) {
        error = path + ": written, but fsync of directory " + parent.string() + " failed: " + errno_text(errno);
        return false;
    }
    return true;
}

bool read_file(const std::string& path, std::string& out, std::string& error) {
    std::error_code ec;
    if (std::filesystem::is_directory(path, ec)) {
        error = path + ": is a directory";
        return false;
    }
    std::ifstream in(path, std::ios::binary);
    if (!in) {
        error = path + ": cannot open: " + errno_text(errno);
        return false;
    }
    std::ostringstream ss;
    ss << in.rdbuf();
    if (in.bad()) {
        error = path + ": read error";
        return false;
    }
    out = std::move(ss).str();
    return true;
}

bool write_file_atomic(const std::string& path, std::string_view contents, std::string& error) {
    namespace fs = std::filesystem;
    const fs::path target(path);
    if (target.filename().empty()) {
        error = path + ": not a file name";
        return false;
    }
    const fs::path dir = target.has_parent_path() ? target.parent_path() : fs::path(".");
    std::string base = target.filename().string();
    base.insert(0, 1, '.');
    base += ".tmp.";
    base = (dir / base).string();

    std::string tmp;
    Fd fd(create_temp_file(base, tmp));
    if (fd.get() < 0) {
        error = path + ": cannot create a temporary file in " + dir.string() + ": " +
                errno_text(errno);
        return false;
    }
    auto fail = [&](const char* what, int err) {
        error = path + ": " + what + ": " + errno_text(err);
        ::unlink(tmp.c_str());
        return false;
    };

    // Keep an existing file's permission bits.
    struct stat st {};
    const bool keep_mode = ::stat(path.c_str(), &st) == 0;
    const char* failed = nullptr;
    if (keep_mode && ::fchmod(fd.get(), st.st_mode & 07777) != 0) {
        failed = "cannot set permissions";
    } else if (!write_all(fd.get(), contents)) {
        failed = "write failed";
    } else if (fsync_retry(fd.get()) != 0) {
        failed = "fsync failed";
    } else if (fd.close() != 0) {
        failed = "close failed";
    } else if (::rename(tmp.c_str(), path.c_str()) != 0) {
        failed = "rename failed";
    }
    if (failed != nullptr) return fail(failed, errno);

    Fd dfd(::open(dir.c_str(), O_RDONLY | O_DIRECTORY | O_CLOEXEC));
    if (dfd.get() < 0) {
        error = path + ": written, but cannot open directory " + dir.string() +
                " to sync it: " + errno_text(errno);
        return false;
    }
    if (fsync_retry(dfd.get()) != 0 && errno != EINVAL) {
        error = path + ": written, but fsync of directory " + dir.string() +
                " failed: " + errno_text(errno);
        return false;
    }
    return true;
}

bool make_directories(const std::string& path, std::string& error) {
    namespace fs = std::filesystem;
    std::error_code ec;
    if (path.empty()) {
        error = "empty directory name";
        return false;
    }
    fs::create_directories(path, ec);
    if (ec) {
        error = path + ": cannot create directory: " + ec.message();
        return false;
    }
    if (!fs::is_directory(path, ec)) {
        error = path + ": exists and is not a directory";
        return false;
    }
    return true;
}

}  // namespace ratslam::io
