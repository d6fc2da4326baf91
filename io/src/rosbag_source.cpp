// ROS 1 bags through Debian's rosbag_storage and the sensor_msgs / nav_msgs
// message headers. Compiled as C++17: the generated message headers use
// std::allocator<void>::rebind, which C++20 removed.
//
// The ROS libraries report errors by throwing (rosbag::BagException and
// others, all std::exception); every call into them is wrapped, and what they
// throw becomes an error naming the bag and, where there is one, the topic.
#include "rosbag_source.hpp"

#include <algorithm>
#include <cctype>
#include <cstdio>
#include <exception>
#include <filesystem>
#include <map>
#include <optional>
#include <utility>
#include <vector>

#include <nav_msgs/Odometry.h>
#include <rosbag/bag.h>
#include <rosbag/view.h>
#include <sensor_msgs/CompressedImage.h>
#include <sensor_msgs/Image.h>

#include <opencv2/core.hpp>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "ratslam_io/files.hpp"
#include "ratslam_io/odometry_pairing.hpp"

namespace ratslam::io {

namespace {

constexpr const char* kImageType = "sensor_msgs/Image";
constexpr const char* kCompressedType = "sensor_msgs/CompressedImage";
constexpr const char* kOdometryType = "nav_msgs/Odometry";

std::string number_text(double v) {
    char buf[32];
    std::snprintf(buf, sizeof buf, "%.9f", v);
    return buf;
}

std::string lower(std::string s) {
    std::transform(s.begin(), s.end(), s.begin(), [](unsigned char c) { return static_cast<char>(std::tolower(c)); });
    return s;
}

// "/a/b" for "a/b", "/a//b/" or "/a/b": topic names compared the way ROS
// resolves them (global, single slashes, no trailing slash).
std::string normalise_topic(const std::string& topic) {
    std::string out = "/";
    for (char c : topic) {
        if (c == '/' && out.back() == '/') continue;
        out += c;
    }
    if (out.size() > 1 && out.back() == '/') out.pop_back();
    return out;
}

std::string join_topic(const std::string& root, const std::string& name) {
    return normalise_topic(root + "/" + name);
}

// A message's time: its header stamp, or (when the publisher left the stamp
// zero, i.e. unset) the time the recorder received it.
double stamp_or_receive_time(const ros::Time& stamp, const rosbag::MessageInstance& m) {
    return stamp.isZero() ? m.getTime().toSec() : stamp.toSec();
}

// Every topic of the bag (normalised name -> name as stored, type).
struct TopicInfo {
    std::string name;
    std::string type;
};
using TopicTable = std::map<std::string, TopicInfo>;

TopicTable list_topics(const rosbag::Bag& bag) {
    TopicTable table;
    rosbag::View all(bag);
    for (const rosbag::ConnectionInfo* c : all.getConnections())
        table[normalise_topic(c->topic)] = TopicInfo{c->topic, c->datatype};
    return table;
}

std::string topics_text(const TopicTable& table) {
    if (table.empty()) return "the bag has no topics";
    std::string out = "its topics:";
    for (const auto& entry : table) out += " " + entry.second.name + " (" + entry.second.type + ")";
    return out;
}

// The image topics OpenRatSLAM reads under a topic_root, in the order tried:
// the image_transport "compressed" topic, the raw image, the plain "image".
std::vector<std::string> image_topic_candidates(const std::string& root) {
    return {join_topic(root, "camera/image/compressed"), join_topic(root, "camera/image"), join_topic(root, "image")};
}

bool is_image_type(const std::string& type) { return type == kImageType || type == kCompressedType; }

// Converts a sensor_msgs/Image to 8-bit grey. Only the encodings a camera
// on a RatSLAM robot sends are read; anything else is named in the error.
bool raw_to_grey(const sensor_msgs::Image& image, cv::Mat& grey, std::string& problem) {
    int channels = 0, code = -1;
    if (image.encoding == "mono8") {
        channels = 1;
    } else if (image.encoding == "rgb8") {
        channels = 3, code = cv::COLOR_RGB2GRAY;
    } else if (image.encoding == "bgr8") {
        channels = 3, code = cv::COLOR_BGR2GRAY;
    } else {
        problem = "image encoding '" + image.encoding + "' is not read (mono8, rgb8 and bgr8 are)";
        return false;
    }
    const std::size_t row_bytes = static_cast<std::size_t>(image.width) * static_cast<std::size_t>(channels);
    if (image.width == 0 || image.height == 0 || image.step < row_bytes ||
        image.data.size() < static_cast<std::size_t>(image.step) * image.height) {
        problem = "malformed " + image.encoding + " image: " + std::to_string(image.width) + "x" +
                  std::to_string(image.height) + ", step " + std::to_string(image.step) + ", " +
                  std::to_string(image.data.size()) + " bytes";
        return false;
    }
    // The message owns the bytes; cv::Mat only looks at them, then copies.
    const cv::Mat view(static_cast<int>(image.height), static_cast<int>(image.width), CV_8UC(channels),
                       const_cast<std::uint8_t*>(image.data.data()), image.step);
    if (code < 0)
        view.copyTo(grey);
    else
        cv::cvtColor(view, grey, code);
    return true;
}

bool compressed_to_grey(const sensor_msgs::CompressedImage& image, cv::Mat& grey, std::string& problem) {
    // image_transport writes e.g. "jpeg", "png" or "rgb8; jpeg compressed bgr8".
    const std::string format = lower(image.format);
    const bool jpeg = format.find("jpeg") != std::string::npos || format.find("jpg") != std::string::npos;
    const bool png = format.find("png") != std::string::npos;
    if (!jpeg && !png) {
        problem = "compressed image format '" + image.format + "' is not read (JPEG and PNG are)";
        return false;
    }
    if (!image.data.empty()) grey = cv::imdecode(image.data, cv::IMREAD_GRAYSCALE);
    if (image.data.empty() || grey.empty()) {
        problem = std::string("cannot decode the ") + (jpeg ? "JPEG" : "PNG") + " data (" +
                  std::to_string(image.data.size()) + " bytes)";
        return false;
    }
    return true;
}

// Decodes one image message into grey pixels and its time.
bool decode_image(const rosbag::MessageInstance& m, cv::Mat& grey, double& t, std::string& problem) {
    if (m.getDataType() == kImageType) {
        const sensor_msgs::Image::ConstPtr image = m.instantiate<sensor_msgs::Image>();
        if (!image) {
            problem = "not a readable sensor_msgs/Image";
            return false;
        }
        t = stamp_or_receive_time(image->header.stamp, m);
        return raw_to_grey(*image, grey, problem);
    }
    const sensor_msgs::CompressedImage::ConstPtr image = m.instantiate<sensor_msgs::CompressedImage>();
    if (!image) {
        problem = "not a readable sensor_msgs/CompressedImage";
        return false;
    }
    t = stamp_or_receive_time(image->header.stamp, m);
    return compressed_to_grey(*image, grey, problem);
}

class RosbagSource final : public FrameSource {
public:
    explicit RosbagSource(std::string path) : path_(std::move(path)) {}

    bool open(const BagTopics& topics, std::string& error);
    bool next(Frame& out, std::string& error) override;
    std::size_t size() const override { return count_; }
    int width() const override { return width_; }
    int height() const override { return height_; }
    bool has_odometry() const override { return track_.has_value(); }
    std::string description() const override {
        return "bag topics: image " + image_topic_ + ", odometry " +
               (track_ ? odometry_topic_ : std::string("none (visual odometry)"));
    }

private:
    bool choose_topics(const BagTopics& topics, const TopicTable& table, std::string& error);
    bool read_odometry(std::string& error);
    bool read_frame(cv::Mat& grey, double& t, std::string& error);
    std::string where(std::size_t message) const {
        return path_ + ": topic " + image_topic_ + ", message " + std::to_string(message);
    }

    std::string path_;
    std::string image_topic_, odometry_topic_;  // as stored in the bag
    rosbag::Bag bag_;
    std::unique_ptr<rosbag::View> frames_;
    rosbag::View::iterator it_;
    std::optional<OdometryTrack> track_;
    std::size_t count_ = 0, index_ = 0;
    int width_ = 0, height_ = 0;
    double last_t_ = 0.0;
    cv::Mat first_, grey_;
    double first_t_ = 0.0;
    bool first_pending_ = false;
};

bool RosbagSource::choose_topics(const BagTopics& topics, const TopicTable& table, std::string& error) {
    auto find = [&](const std::string& topic) { return table.find(normalise_topic(topic)); };
    if (!topics.image.empty()) {
        const auto it = find(topics.image);
        if (it == table.end()) {
            error = path_ + ": image topic " + topics.image + " is not in the bag (" + topics_text(table) + ")";
            return false;
        }
        image_topic_ = it->second.name;
    } else {
        for (const std::string& candidate : image_topic_candidates(topics.topic_root)) {
            const auto it = find(candidate);
            if (it != table.end() && is_image_type(it->second.type)) {
                image_topic_ = it->second.name;
                break;
            }
        }
        if (image_topic_.empty()) {
            std::string tried;
            for (const std::string& c : image_topic_candidates(topics.topic_root)) tried += (tried.empty() ? "" : ", ") + c;
            error = path_ + ": no image topic: none of " + tried + " (topic_root '" + topics.topic_root +
                    "') is in the bag (" + topics_text(table) + "); give one with --image-topic";
            return false;
        }
    }
    const std::string image_type = find(image_topic_)->second.type;
    if (!is_image_type(image_type)) {
        error = path_ + ": topic " + image_topic_ + " holds " + image_type + ", not " + kImageType + " or " +
                kCompressedType;
        return false;
    }

    const std::string wanted = topics.odometry.empty() ? join_topic(topics.topic_root, "odom") : topics.odometry;
    const auto odo = find(wanted);
    if (odo == table.end()) {
        if (topics.odometry.empty()) return true;  // no odometry: visual odometry
        error = path_ + ": odometry topic " + topics.odometry + " is not in the bag (" + topics_text(table) + ")";
        return false;
    }
    if (odo->second.type != kOdometryType) {
        error = path_ + ": topic " + odo->second.name + " holds " + odo->second.type + ", not " + kOdometryType;
        return false;
    }
    odometry_topic_ = odo->second.name;
    return true;
}

// Reads the whole odometry topic up front (small next to the images), so a
// frame can be paired with the odometry around its stamp whatever order the
// recorder wrote the two topics in.
bool RosbagSource::read_odometry(std::string& error) {
    std::vector<TwistSample> samples;
    rosbag::View view(bag_, rosbag::TopicQuery(odometry_topic_));
    std::size_t n = 0;
    for (const rosbag::MessageInstance& m : view) {
        const nav_msgs::Odometry::ConstPtr odo = m.instantiate<nav_msgs::Odometry>();
        if (!odo) {
            error = path_ + ": topic " + odometry_topic_ + ", message " + std::to_string(n) + ": not a readable " +
                    kOdometryType;
            return false;
        }
        // As OpenRatSLAM: forward speed and yaw rate of the robot's own frame.
        samples.push_back(TwistSample{stamp_or_receive_time(odo->header.stamp, m), odo->twist.twist.linear.x,
                                      odo->twist.twist.angular.z});
        ++n;
    }
    track_.emplace(std::move(samples));
    return true;
}

bool RosbagSource::read_frame(cv::Mat& grey, double& t, std::string& error) {
    std::string problem;
    const rosbag::MessageInstance& m = *it_;
    bool decoded = false;
    try {
        decoded = decode_image(m, grey, t, problem);
    } catch (const std::exception& e) {
        // The message could not be deserialised or decoded: a chunk cut
        // short, or bytes that do not match the message definition.
        problem = std::string("cannot read the message (truncated or corrupt?): ") + e.what();
    }
    if (!decoded) {
        error = where(index_) + " (t " + number_text(m.getTime().toSec()) + "): " + problem;
        return false;
    }
    ++it_;
    return true;
}

bool RosbagSource::open(const BagTopics& topics, std::string& error) {
    std::error_code ec;
    if (!std::filesystem::is_regular_file(path_, ec)) {
        error = path_ + ": no such bag file";
        return false;
    }
    try {
        bag_.open(path_, rosbag::bagmode::Read);
    } catch (const std::exception& e) {
        error = path_ + ": not a readable ROS bag (truncated or corrupt?): " + e.what();
        return false;
    }
    try {
        const TopicTable table = list_topics(bag_);
        if (!choose_topics(topics, table, error)) return false;
        if (!odometry_topic_.empty() && !read_odometry(error)) return false;
        frames_ = std::make_unique<rosbag::View>(bag_, rosbag::TopicQuery(image_topic_));
        count_ = frames_->size();
        it_ = frames_->begin();
        if (it_ == frames_->end()) {
            error = path_ + ": topic " + image_topic_ + " has no messages";
            return false;
        }
        // Decode frame 0 now: the engine needs the image size before it starts.
        if (!read_frame(first_, first_t_, error)) return false;
    } catch (const std::exception& e) {
        error = path_ + ": cannot read the bag (truncated or corrupt?): " + e.what();
        return false;
    }
    width_ = first_.cols;
    height_ = first_.rows;
    first_pending_ = true;
    return true;
}

bool RosbagSource::next(Frame& out, std::string& error) {
    error.clear();
    cv::Mat* grey = &grey_;
    double t = 0.0;
    if (first_pending_) {
        first_pending_ = false;
        grey = &first_, t = first_t_;
    } else {
        try {
            if (it_ == frames_->end()) return false;
            if (!read_frame(grey_, t, error)) return false;
        } catch (const std::exception& e) {
            error = where(index_) + ": cannot read the bag (truncated or corrupt?): " + e.what();
            return false;
        }
        if (grey_.cols != width_ || grey_.rows != height_) {
            error = where(index_) + ": size " + std::to_string(grey_.cols) + "x" + std::to_string(grey_.rows) +
                    " differs from the first frame's " + std::to_string(width_) + "x" + std::to_string(height_);
            return false;
        }
        if (!(t > last_t_)) {
            error = where(index_) + ": stamp " + number_text(t) + " is not after the previous frame's " +
                    number_text(last_t_) + " (frames are read in the order they were recorded)";
            return false;
        }
    }
    // The first frame has no previous one: its motion is unknown, and ignored.
    const MeanSpeeds speeds = index_ == 0 || !track_ ? MeanSpeeds{} : track_->mean(last_t_, t);
    out.index = index_++;
    out.t = t;
    out.vtrans = speeds.vtrans;
    out.vrot = speeds.vrot;
    out.width = width_;
    out.height = height_;
    out.pixels.resize(static_cast<std::size_t>(width_) * static_cast<std::size_t>(height_));
    for (int y = 0; y < height_; ++y)
        std::copy_n(grey->ptr<std::uint8_t>(y), width_, out.pixels.data() + static_cast<std::size_t>(y) * width_);
    last_t_ = t;
    return true;
}

// --- writing ---------------------------------------------------------------

bool to_ros_time(double t, ros::Time& out, std::size_t frame, std::string& error) {
    if (!(t > 0.0) || t > 4294967295.0) {
        error = "frame " + std::to_string(frame) + ": time " + number_text(t) +
                " s is not a ROS time (it must be positive; shift the times with --time-offset)";
        return false;
    }
    out.fromSec(t);
    return true;
}

sensor_msgs::Image mono8_message(const Frame& f, const ros::Time& stamp) {
    sensor_msgs::Image image;
    image.header.stamp = stamp;
    image.header.seq = static_cast<std::uint32_t>(f.index);
    image.height = static_cast<std::uint32_t>(f.height);
    image.width = static_cast<std::uint32_t>(f.width);
    image.encoding = "mono8";
    image.step = static_cast<std::uint32_t>(f.width);
    image.data = f.pixels;
    return image;
}

// The speeds of frame i hold over (t[i-1], t[i]]: one odometry message
// stamped at the previous frame's time carries them, which the reader's
// pairing rule turns back into exactly these speeds for frame i.
nav_msgs::Odometry odometry_message(const Frame& f, const ros::Time& previous_stamp) {
    nav_msgs::Odometry odo;
    odo.header.stamp = previous_stamp;
    odo.header.seq = static_cast<std::uint32_t>(f.index);
    odo.twist.twist.linear.x = f.vtrans;
    odo.twist.twist.angular.z = f.vrot;
    return odo;
}

bool write_frames(FrameSource& source, rosbag::Bag& bag, const BagWriteTopics& topics, double offset,
                  std::string& error) {
    Frame f;
    ros::Time previous;
    while (source.next(f, error)) {
        ros::Time stamp;
        if (!to_ros_time(f.t + offset, stamp, f.index, error)) return false;
        if (f.index > 0 && source.has_odometry()) bag.write(topics.odometry, previous, odometry_message(f, previous));
        bag.write(topics.image, stamp, mono8_message(f, stamp));
        previous = stamp;
    }
    return error.empty();
}

}  // namespace

std::unique_ptr<FrameSource> open_rosbag_source(const std::string& path, const BagTopics& topics,
                                                std::string& error) {
    auto source = std::make_unique<RosbagSource>(path);
    if (!source->open(topics, error)) return nullptr;
    return source;
}

bool write_rosbag(FrameSource& source, const std::string& path, const BagWriteTopics& topics, double time_offset,
                  std::string& error) {
    const std::string tmp = temp_path_beside(path);
    bool ok = false;
    try {
        rosbag::Bag bag;
        bag.open(tmp, rosbag::bagmode::Write);
        ok = write_frames(source, bag, topics, time_offset, error);
        bag.close();
    } catch (const std::exception& e) {
        error = std::string("cannot write the bag: ") + e.what();
    }
    if (!ok) {
        std::error_code ec;
        std::filesystem::remove(tmp, ec);
        error = path + ": " + error;
        return false;
    }
    return commit_temp(tmp, path, error);
}

}  // namespace ratslam::io
