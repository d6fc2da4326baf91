#include "convert.hpp"

#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <memory>
#include <string>

#include "ratslam_io/frame_source.hpp"
#include "replay.hpp"

namespace ratslam::tools {

namespace {

struct ConvertOptions {
    std::string input, out, config, image_topic, odom_topic;
    io::BagWriteTopics write_topics;
    double time_offset = 0.0;
};

void usage(std::FILE* f) {
    std::fputs(
        "usage: ratslam convert BAG --out DATASET [--config FILE] [--image-topic T] [--odom-topic T]\n"
        "       ratslam convert DATASET --out BAG [--time-offset S] [--image-topic T] [--odom-topic T]\n"
        "  BAG -> DATASET  frames as 8-bit grey PGM, odometry.csv paired by timestamp as replay\n"
        "                  pairs them (topics as for replay: options, else the config's topic_root)\n"
        "  DATASET -> BAG  sensor_msgs/Image (mono8) on /camera/image and nav_msgs/Odometry on /odom\n"
        "                  (or the topics given); --time-offset S adds S seconds to every time (ROS\n"
        "                  times must be positive: a dataset that starts at t = 0 needs it)\n",
        f);
}

// Parses the arguments; returns -1 to go on, else the exit code.
int parse(int argc, char** argv, ConvertOptions& o) {
    for (int i = 1; i < argc; ++i) {
        const std::string a = argv[i];
        const std::pair<const char*, std::string*> text_options[] = {
            {"--out", &o.out}, {"--config", &o.config}, {"--image-topic", &o.image_topic},
            {"--odom-topic", &o.odom_topic}};
        std::string* target = nullptr;
        for (const auto& [name, t] : text_options)
            if (a == name) target = t;
        if (a == "-h" || a == "--help") {
            usage(stdout);
            return 0;
        } else if ((target != nullptr || a == "--time-offset") && i + 1 >= argc) {
            std::fprintf(stderr, "ratslam convert: %s needs a value\n", a.c_str());
            return 2;
        } else if (target != nullptr) {
            *target = argv[++i];
        } else if (a == "--time-offset") {
            const char* v = argv[++i];
            char* end = nullptr;
            o.time_offset = std::strtod(v, &end);
            if (end == v || *end != '\0') {
                std::fprintf(stderr, "ratslam convert: --time-offset expects seconds, got '%s'\n", v);
                return 2;
            }
        } else if (!a.empty() && a[0] == '-') {
            std::fprintf(stderr, "ratslam convert: unknown option '%s'\n", a.c_str());
            usage(stderr);
            return 2;
        } else if (o.input.empty()) {
            o.input = a;
        } else {
            std::fprintf(stderr, "ratslam convert: more than one input given ('%s')\n", a.c_str());
            return 2;
        }
    }
    if (o.input.empty() || o.out.empty()) {
        usage(stderr);
        return 2;
    }
    return -1;
}

int bag_to_dataset(const ConvertOptions& o) {
    Params params;
    io::GeneralConfig general;
    std::string config_path, error;
    if (!resolve_config(o.config, o.input, {}, params, general, config_path)) return 1;
    const std::unique_ptr<io::FrameSource> source =
        io::open_frame_source(o.input, io::BagTopics{o.image_topic, o.odom_topic, general.topic_root}, error);
    if (!source) {
        std::fprintf(stderr, "ratslam convert: %s\n", error.c_str());
        return 1;
    }
    std::fprintf(stderr, "ratslam convert: %s\n", source->description().c_str());
    if (!io::write_dataset_directory(*source, o.out, error)) {
        std::fprintf(stderr, "ratslam convert: %s\n", error.c_str());
        return 1;
    }
    if (!source->has_odometry())
        std::fprintf(stderr,
                     "ratslam convert: the bag has no odometry: odometry.csv holds zeros; replay %s with "
                     "--odometry visual\n",
                     o.out.c_str());
    std::printf("%s: %zu frames (%dx%d)\n", o.out.c_str(), source->size(), source->width(), source->height());
    return 0;
}

int dataset_to_bag(const ConvertOptions& o) {
    std::string error;
    if (!io::have_rosbag_support()) {
        std::fprintf(stderr, "ratslam convert: %s\n", io::no_rosbag_support_error(o.out).c_str());
        return 1;
    }
    const std::unique_ptr<io::FrameSource> source = io::open_frame_source(o.input, io::BagTopics{}, error);
    if (!source) {
        std::fprintf(stderr, "ratslam convert: %s\n", error.c_str());
        return 1;
    }
    io::BagWriteTopics topics;
    if (!o.image_topic.empty()) topics.image = o.image_topic;
    if (!o.odom_topic.empty()) topics.odometry = o.odom_topic;
    if (!io::write_rosbag(*source, o.out, topics, o.time_offset, error)) {
        std::fprintf(stderr, "ratslam convert: %s\n", error.c_str());
        return 1;
    }
    std::printf("%s: %zu frames (%dx%d) on %s, odometry on %s\n", o.out.c_str(), source->size(), source->width(),
                source->height(), topics.image.c_str(), topics.odometry.c_str());
    return 0;
}

}  // namespace

int convert_main(int argc, char** argv) {
    ConvertOptions o;
    if (const int code = parse(argc, argv, o); code >= 0) return code;
    if (io::is_rosbag(o.input)) return bag_to_dataset(o);
    if (std::filesystem::path(o.out).extension() == ".bag") return dataset_to_bag(o);
    std::fprintf(stderr, "ratslam convert: one side must be a ROS bag: %s is not one and %s does not end in .bag\n",
                 o.input.c_str(), o.out.c_str());
    return 2;
}

}  // namespace ratslam::tools
