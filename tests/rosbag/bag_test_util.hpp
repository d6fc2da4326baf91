// Helpers of the ROS bag tests: a synthetic recording, written both as a ROS 1
// bag (with rosbag_storage and the message types directly, not through the
// code under test) and as a dataset directory holding the same data.
// Compiled as C++17, like everything that includes the ROS message headers.
#pragma once

#include <cstdint>
#include <filesystem>
#include <string>
#include <vector>

#include <ros/time.h>

namespace ratslam::bag_test {

namespace fs = std::filesystem;

// Frames (8-bit grey), their stamps and the mean speeds of each frame
// interval (frame 0's are 0).
struct Recording {
    int width = 64, height = 48;
    std::vector<std::vector<std::uint8_t>> frames;
    std::vector<ros::Time> stamps;
    std::vector<double> vtrans, vrot;
};

// `n` frames 0.1 s apart from t = 100 s, a texture that changes from frame to
// frame, driving at 0.3 to 0.6 m/s and turning at -0.12 to 0.12 rad/s.
Recording make_recording(std::size_t n, int width = 64, int height = 48);

enum class ImageKind { Mono8, Rgb8, Bgr8, Jpeg, Png };

struct BagStyle {
    ImageKind kind = ImageKind::Mono8;
    std::string image_topic = "/camera/image";
    std::string odometry_topic = "/odom";  // empty: the bag has no odometry
    // The odometry reaches the recorder 0.25 s after its stamp and is written
    // after all the images, newest first: out of order in time both ways.
    bool odometry_late = false;
    bool zero_stamps = false;  // header stamps left 0 (the receive times are the stamps)
    bool lz4 = false;          // LZ4-compressed chunks
};

// Writes the recording as a bag: per frame an image message and, for frame
// i >= 1, one nav_msgs/Odometry stamped at frame i-1's time with frame i's
// speeds (so the speeds hold over the frame's interval).
void write_bag(const fs::path& file, const Recording& rec, const BagStyle& style);

// The frames as the bag reader sees them (JPEG is lossy: decoded again).
Recording as_read(const Recording& rec, ImageKind kind);

// The same data as a dataset directory: frames/NNNNNN.pgm, odometry.csv with
// t = the stamps in seconds, and config.ini (`config` text) if not empty.
void write_dataset(const fs::path& dir, const Recording& rec, const std::string& config = "");

// A config for 64x48 frames (the tiny dataset's), with optional [general] lines.
std::string tiny_config(const std::string& general = "");

std::string read_text(const fs::path& file);
void write_text(const fs::path& file, const std::string& text);

}  // namespace ratslam::bag_test
