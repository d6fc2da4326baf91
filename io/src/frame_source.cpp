#include "ratslam_io/frame_source.hpp"

#include <cstring>
#include <fstream>
#include <filesystem>

#ifdef RATSLAM_HAVE_ROSBAG
#include "rosbag_source.hpp"
#endif

namespace ratslam::io {

namespace {

// A dataset directory or video file, through DatasetReader.
class DatasetSource final : public FrameSource {
public:
    bool open(const std::string& path, std::string& error) { return reader_.open(path, error); }
    bool next(Frame& out, std::string& error) override { return reader_.next(out, error); }
    std::size_t size() const override { return reader_.size(); }
    int width() const override { return reader_.width(); }
    int height() const override { return reader_.height(); }
    bool has_odometry() const override { return true; }
    std::string description() const override { return {}; }

private:
    DatasetReader reader_;
};

bool starts_with_bag_magic(const std::string& path) {
    static constexpr char kMagic[] = "#ROSBAG V2.0";
    char head[sizeof kMagic - 1] = {};
    std::ifstream in(path, std::ios::binary);
    return in.read(head, sizeof head) && std::memcmp(head, kMagic, sizeof head) == 0;
}

}  // namespace

bool is_rosbag(const std::string& path) {
    std::error_code ec;
    if (std::filesystem::is_directory(path, ec)) return false;
    return std::filesystem::path(path).extension() == ".bag" || starts_with_bag_magic(path);
}

bool have_rosbag_support() {
#ifdef RATSLAM_HAVE_ROSBAG
    return true;
#else
    return false;
#endif
}

std::string no_rosbag_support_error(const std::string& path) {
    return path +
           ": is a ROS bag, but this build has no ROS bag support (install the packages of "
           "scripts/install-deps.sh and configure with -DRATSLAM_WITH_ROSBAG=ON)";
}

std::unique_ptr<FrameSource> open_frame_source(const std::string& path, const BagTopics& topics,
                                               std::string& error) {
    if (is_rosbag(path)) {
#ifdef RATSLAM_HAVE_ROSBAG
        return open_rosbag_source(path, topics, error);
#else
        (void)topics;
        error = no_rosbag_support_error(path);
        return nullptr;
#endif
    }
    auto source = std::make_unique<DatasetSource>();
    if (!source->open(path, error)) return nullptr;
    return source;
}

}  // namespace ratslam::io
