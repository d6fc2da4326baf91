#include "bag_test_util.hpp"

#include <algorithm>
#include <cstdio>
#include <fstream>
#include <sstream>
#include <stdexcept>

#include <nav_msgs/Odometry.h>
#include <rosbag/bag.h>
#include <sensor_msgs/CompressedImage.h>
#include <sensor_msgs/Image.h>

#include <opencv2/core.hpp>
#include <opencv2/imgcodecs.hpp>

namespace ratslam::bag_test {

namespace {

const std::vector<std::uint8_t>& checked(const std::vector<std::uint8_t>& v) {
    if (v.empty()) throw std::runtime_error("encoding failed");
    return v;
}

cv::Mat grey_mat(const Recording& rec, std::size_t i) {
    return cv::Mat(rec.height, rec.width, CV_8UC1, const_cast<std::uint8_t*>(rec.frames[i].data()));
}

std::vector<std::uint8_t> compressed(const Recording& rec, std::size_t i, ImageKind kind) {
    std::vector<std::uint8_t> bytes;
    cv::imencode(kind == ImageKind::Jpeg ? ".jpg" : ".png", grey_mat(rec, i), bytes);
    return checked(bytes);
}

// Grey g as the colour (g, g, g): every grey conversion gives g back.
std::vector<std::uint8_t> colour(const std::vector<std::uint8_t>& grey) {
    std::vector<std::uint8_t> out;
    out.reserve(grey.size() * 3);
    for (std::uint8_t g : grey) out.insert(out.end(), {g, g, g});
    return out;
}

void write_image(rosbag::Bag& bag, const Recording& rec, std::size_t i, const BagStyle& style) {
    const ros::Time stamp = style.zero_stamps ? ros::Time() : rec.stamps[i];
    if (style.kind == ImageKind::Jpeg || style.kind == ImageKind::Png) {
        sensor_msgs::CompressedImage m;
        m.header.stamp = stamp;
        m.format = style.kind == ImageKind::Jpeg ? "jpeg" : "png";
        m.data = compressed(rec, i, style.kind);
        bag.write(style.image_topic, rec.stamps[i], m);
        return;
    }
    sensor_msgs::Image m;
    m.header.stamp = stamp;
    m.width = static_cast<std::uint32_t>(rec.width);
    m.height = static_cast<std::uint32_t>(rec.height);
    const bool mono = style.kind == ImageKind::Mono8;
    m.encoding = mono ? "mono8" : style.kind == ImageKind::Rgb8 ? "rgb8" : "bgr8";
    m.step = m.width * (mono ? 1 : 3);
    m.data = mono ? rec.frames[i] : colour(rec.frames[i]);
    bag.write(style.image_topic, rec.stamps[i], m);
}

void write_odometry(rosbag::Bag& bag, const Recording& rec, std::size_t i, const BagStyle& style) {
    nav_msgs::Odometry m;
    const ros::Time stamp = rec.stamps[i - 1];
    m.header.stamp = style.zero_stamps ? ros::Time() : stamp;
    m.twist.twist.linear.x = rec.vtrans[i];
    m.twist.twist.angular.z = rec.vrot[i];
    const ros::Time received = style.odometry_late ? stamp + ros::Duration(0.25) : stamp;
    bag.write(style.odometry_topic, received, m);
}

}  // namespace

Recording make_recording(std::size_t n, int width, int height) {
    Recording rec;
    rec.width = width;
    rec.height = height;
    for (std::size_t i = 0; i < n; ++i) {
        std::vector<std::uint8_t> px(static_cast<std::size_t>(width * height));
        for (int r = 0; r < height; ++r)
            for (int c = 0; c < width; ++c)
                px[static_cast<std::size_t>(r * width + c)] = static_cast<std::uint8_t>(
                    (c * 7 + r * 13 + static_cast<int>(i) * 5 + ((c * r) % 17) * 3) & 0xff);
        rec.frames.push_back(std::move(px));
        // 100 s + i tenths: exact in nanoseconds.
        rec.stamps.emplace_back(100 + static_cast<std::uint32_t>(i / 10),
                                static_cast<std::uint32_t>(i % 10) * 100000000u);
        // Speeds that change every frame, so a frame paired with another
        // frame's odometry changes the map.
        const double k = static_cast<double>(i % 7);
        rec.vtrans.push_back(i == 0 ? 0.0 : 0.3 + 0.05 * k);
        rec.vrot.push_back(i == 0 ? 0.0 : 0.04 * (k - 3.0));
    }
    return rec;
}

void write_bag(const fs::path& file, const Recording& rec, const BagStyle& style) {
    rosbag::Bag bag;
    bag.open(file.string(), rosbag::bagmode::Write);
    if (style.lz4) bag.setCompression(rosbag::compression::LZ4);
    const bool odometry = !style.odometry_topic.empty();
    for (std::size_t i = 0; i < rec.frames.size(); ++i) {
        if (odometry && !style.odometry_late && i > 0) write_odometry(bag, rec, i, style);
        write_image(bag, rec, i, style);
    }
    if (odometry && style.odometry_late)
        for (std::size_t i = rec.frames.size() - 1; i > 0; --i) write_odometry(bag, rec, i, style);
    bag.close();
}

Recording as_read(const Recording& rec, ImageKind kind) {
    if (kind != ImageKind::Jpeg) return rec;
    Recording out = rec;
    for (std::size_t i = 0; i < rec.frames.size(); ++i) {
        const cv::Mat decoded = cv::imdecode(compressed(rec, i, kind), cv::IMREAD_GRAYSCALE);
        out.frames[i].assign(decoded.datastart, decoded.dataend);
    }
    return out;
}

void write_dataset(const fs::path& dir, const Recording& rec, const std::string& config) {
    fs::create_directories(dir / "frames");
    std::string odometry = "t,vtrans,vrot\n";
    for (std::size_t i = 0; i < rec.frames.size(); ++i) {
        char name[32];
        std::snprintf(name, sizeof name, "%06zu.pgm", i);
        std::ofstream out(dir / "frames" / name, std::ios::binary);
        out << "P5\n" << rec.width << " " << rec.height << "\n255\n";
        out.write(reinterpret_cast<const char*>(rec.frames[i].data()), static_cast<std::streamsize>(rec.frames[i].size()));
        char row[128];
        std::snprintf(row, sizeof row, "%.17g,%.17g,%.17g\n", rec.stamps[i].toSec(), rec.vtrans[i], rec.vrot[i]);
        odometry += row;
    }
    write_text(dir / "odometry.csv", odometry);
    if (!config.empty()) write_text(dir / "config.ini", config);
}

std::string tiny_config(const std::string& general) {
    return (general.empty() ? std::string() : "[general]\n" + general + "\n") +
           "[ratslam]\n"
           "template_x_size=32\n"
           "template_y_size=12\n"
           "vt_shift_match=4\n"
           "vt_step_match=1\n"
           "vt_match_threshold=0.06\n"
           "pc_dim_xy=30\n"
           "exp_loops=20\n";
}

std::string read_text(const fs::path& file) {
    std::ifstream in(file, std::ios::binary);
    std::ostringstream ss;
    ss << in.rdbuf();
    return ss.str();
}

void write_text(const fs::path& file, const std::string& text) {
    std::ofstream out(file, std::ios::binary);
    out << text;
}

}  // namespace ratslam::bag_test
